# One node of an agent's plan (cotrack::msg::dds_::PlanNode_ on DDS).
float64[3] p  # position, world frame [m]
float64[4] q  # attitude body->world, unit quaternion (w, x, y, z)
