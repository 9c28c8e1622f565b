# Elbow configuration (franka_ros2 jazzy's fields)
float64[2] position
float64[2] desired_position
float64[2] commanded_position
float64[2] commanded_velocity
float64[2] commanded_acceleration
