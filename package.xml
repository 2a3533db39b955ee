<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pe_ros</name>
  <version>0.1.0</version>
  <description>Live multi-vehicle pursuit-evasion in flow fields: flow-field server, simulated fleet, Zermelo-Voronoi / reachability planner, GT-DDP controller, Rerun bridge.</description>
  <maintainer email="maintainers@pe-ros.org">pe_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- Every key below is checked by tests/test_ros_package.py against docs/ros_distribution.md's
       table: ROS packages of the distribution, or rosdep keys of rosdistro's rosdep/python.yaml.
       rosdep has no key for rerun-sdk, xarray and h5netcdf: install them with pip
       (requirements/runtime.txt) in the venv of docs/ros_distribution.md. -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>pe_ros_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-skimage</exec_depend>
  <exec_depend>python3-h5py</exec_depend>
  <!-- pip-installer keys: on Ubuntu 24.04 rosdep refuses them (PEP 668) unless
       PIP_BREAK_SYSTEM_PACKAGES=1; skip them (skip-keys) and pip-install into the venv -->
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>mcap-ros2-support</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
