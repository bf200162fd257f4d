# Two particles collide in flight.

std_msgs/Header header            # stamp: the exact simulation time of contact
uint32 i                          # id of one particle
uint32 j                          # id of the other particle

geometry_msgs/Point point         # contact point on the line of centres [m]
geometry_msgs/Vector3 normal      # unit contact normal, from i towards j
float64 normal_speed              # normal approach speed before contact [m/s] (>= 0)
float64 energy_lost               # kinetic energy dissipated by the collision [J] (>= 0)
float64 restitution               # coefficient of restitution applied (1 = elastic)
bool same_burst                   # true when i and j were ejected by the same burst

geometry_msgs/Vector3 velocity_before_i  # [m/s]
geometry_msgs/Vector3 velocity_before_j  # [m/s]
geometry_msgs/Vector3 velocity_after_i   # [m/s]
geometry_msgs/Vector3 velocity_after_j   # [m/s]
