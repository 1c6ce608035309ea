# Winding temperatures of the master's modelled motors (thesis 4.6) and the
# torque limits derated from them. Arrays are indexed like joint_names.
std_msgs/Header header
string[] joint_names               # joints whose motor has a thermal model
float64[] winding_temperature_c    # winding temperature (degC)
float64[] housing_temperature_c    # housing / stator temperature (degC)
float64[] current_a                # motor current estimated from the command, |tau| / (N k_t) (A)
float64[] torque_limit_nm          # joint torque limit after derating (N m)
bool[] forced_air                  # the motor's fan is running
