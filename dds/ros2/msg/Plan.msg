# An agent's planned poses at its horizon nodes (cotrack::msg::dds_::Plan_ on DDS,
# topic rt/<namespace>/plans, i.e. /<namespace>/plans in ROS 2).
uint32 sender
uint32 sequence_number
float64 start_stamp   # time of node 0 [s], team clock
float64 node_spacing  # [s]
uint32 node_count     # nodes in use, 1..64
PlanNode[64] nodes
