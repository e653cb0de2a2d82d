# One agent's camera measurement of the target (cotrack::msg::dds_::CameraMeasurement_
# on DDS, topic rt/<namespace>/camera_measurements, i.e. /<namespace>/camera_measurements).
uint32 sender
uint32 sequence_number
float64 stamp            # time the image was taken [s], team clock
float64[3] z             # target position, world frame [m]
float64[9] covariance    # R, row-major [m^2]
