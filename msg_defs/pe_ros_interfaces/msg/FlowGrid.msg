# A flow field sampled on a regular Cartesian grid at one time.
# Components are flattened in C order over (nx, ny, nz); for 2D fields nz = 1 and
# w is empty. header.stamp is the simulation time the sample belongs to.
std_msgs/Header header
string model                        # flow model name, e.g. "uniform_time_varying"
uint8 dimension                     # 2 or 3
float64[3] origin                   # [m] position of grid index (0, 0, 0)
float64[3] spacing                  # [m]
uint32[3] shape                     # (nx, ny, nz)
float64 speed_bound                 # upper bound of |w| over the domain and time [m/s]
float64[] u                         # x component [m/s]
float64[] v                         # y component [m/s]
float64[] w                         # z component [m/s] (3D only)
# A stochastic flow W = F dt + G dw (eq. 126): u, v, w above are the drift F (the mean field)
# and G is sampled at the same nodes. Empty / 0 for a deterministic flow.
uint32 noise_dimension              # m, the number of Wiener inputs
float64[] diffusion                 # G, row-major (n_nodes, d, m), nodes in the order of u [m/s^0.5]
