# Chapter 4 plan of the planner's last level-set solve (header.stamp: when it was solved).
# fronts: zero level sets (eq. 93) of every player at a few predicted times from the start
#   of the fronts to the capture time (or the end of the solve on escape), as line
#   segments (2 points each). Entry i is the front of player front_ids[i] at the absolute
#   sim time front_times[i] [s]; ids repeat, once per time; its front_segments[i] segments
#   are the next 2 * front_segments[i] points of front_points.
# usable set: boundary of the evader's usable reachable set (Definition 4.3) at the
#   times usable_times[j] [s] (the same times as the fronts); usable_segments[j] segments
#   of usable_points belong to usable_times[j]; 0 segments = empty (always so at capture).
# paths: backtracked optimal paths (eqs. 99-102); path_lengths[i] points of path_points
#   belong to path_ids[i] (the evader only when its optimal path is unique, eq. 103).
std_msgs/Header header
string evader_id
string status                       # captured | escaped
float64 capture_time                # absolute sim time [s]; NaN on escape
geometry_msgs/Point capture_point   # X_f (eq. 87)
string[] front_ids
float64[] front_times
uint32[] front_segments
geometry_msgs/Point[] front_points
float64[] usable_times
uint32[] usable_segments
geometry_msgs/Point[] usable_points
string[] path_ids
uint32[] path_lengths
geometry_msgs/Point[] path_points
# Chapter 6 (a stochastic flow; all empty, and confidence/probability NaN, for a
#   deterministic plan). capture_time above is then Prop. 6.1's expected capture time T,
#   capture_point its X_f; the fronts and paths are the mean game's (eqs. 139-140).
float64 confidence                  # beta of the ellipses (alpha = chi-squared quantile)
float64 probability                 # beta^2: the probability Prop. 6.1 gives capture by T
# augmented sets (Def. 6.3, R + E, pursuers without the capture radius): boundary of player
#   augmented_ids[i] at augmented_times[i] [s] (the front times), augmented_segments[i]
#   segments (2 points each) of augmented_points
string[] augmented_ids
float64[] augmented_times
uint32[] augmented_segments
geometry_msgs/Point[] augmented_points
# confidence ellipses at T: vehicle ellipse_ids[i], mean position ellipse_centers[i] [m],
#   covariance Sigma = ellipse_covariances[4i:4i+4] (2x2 row-major) [m^2]; the ellipse is
#   (Y - c)' Sigma^-1 (Y - c) <= chi2 quantile of confidence (2 dof)
string[] ellipse_ids
float64[] ellipse_covariances
geometry_msgs/Point[] ellipse_centers
