# lego_planner as Nav2's planner server: merge this block into your nav2_params.yaml in place of
# the planner_server block, and start lego_planner_node under that name instead of Nav2's
# planner_server (its action compute_path_to_pose and service is_path_valid keep Nav2's names
# and types, so bt_navigator, the behavior trees and nav2_simple_commander's getPath work as they are):
#
#   ros2 launch lego_planner_ros planner.launch.py node_name:=planner_server autostart:=false \
#       params_file:=/path/to/nav2_params.yaml
#
# and keep planner_server in lifecycle_manager_navigation's node_names (it configures and activates
# the node). The names below that Nav2 also uses mean the same there; Nav2 keeps the planner's
# own under the plugin's namespace (GridBased.tolerance, GridBased.allow_unknown, ...) and the
# footprint in the global costmap, this node reads them flat. The node plans on the static map
# (topic map, from map_server), not on the global costmap's obstacle layers.
planner_server:
  ros__parameters:
    autostart: false                      # lifecycle_manager_navigation drives the transitions
    planner_id: GridBased                 # the planner_id the behavior trees ask for
    frame_id: map                         # Nav2: global_costmap.global_frame
    robot_base_frame: base_link           # Nav2: global_costmap.robot_base_frame (start pose from TF)
    transform_tolerance: 0.1              # Nav2: transform_tolerance (seconds to wait for TF)
    robot_radius: 0.22                    # Nav2: global_costmap.robot_radius (obstacle inflation)
    tolerance: 0.5                        # Nav2: GridBased.tolerance (a blocked goal may move this far)
    allow_unknown: true                   # Nav2: GridBased.allow_unknown
    use_final_approach_orientation: false # Nav2: GridBased.use_final_approach_orientation
    # this planner's own (config/planner.yaml explains each)
    sampler: lego
    model_path: models/lego_maps.pt
    num_samples: 500
    planning_timeout: 2.0
