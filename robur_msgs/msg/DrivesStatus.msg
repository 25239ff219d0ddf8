# Telemetry of the four drives, published by hw_sim (or a real drive bridge).
std_msgs/Header header       # stamp = simulation time of the sample
float64 supply_voltage       # V, bus voltage at the drives
DriveStatus[] drives         # motor_1 .. motor_4
