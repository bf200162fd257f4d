# One explosion at the vent: the particles it ejects, at the moment it happens.
# All arrays have one entry per particle, in the same order as ids.

std_msgs/Header header            # stamp: the exact simulation time of the burst
uint32 burst                      # burst index, 0-based, in time order

uint32[] ids                      # particle ids (the same ids as Deposit.id, Collision.i/j)
geometry_msgs/Point[] positions   # ejection positions [m], vent frame (z up)
geometry_msgs/Vector3[] velocities  # ejection velocities [m/s]
float64[] diameters               # [m]
float64[] densities               # [kg/m^3]
float64[] masses                  # [kg]
