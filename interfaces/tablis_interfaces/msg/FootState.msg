# Balance-assist state of one foot.
uint8 SUPPORT = 0                  # on the floor, carrying load; XY and yaw locked
uint8 SWING = 1                    # in the air, following the operator
uint8 LOCKED_FOR_LANDING = 2       # forced to stay on / return to the floor
uint8 LANDING = 3                  # descending under the landing-velocity limit

uint8 state                        # one of the constants above
float64 height_above_floor_m       # sole height above its floor (m)
float64 floor_height_m             # floor height under this foot (m, world z)
bool measured_contact              # contact seen by the force sensor
