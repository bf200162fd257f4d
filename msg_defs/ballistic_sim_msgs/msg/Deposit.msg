# A particle lands (reaches the ground) and leaves the simulation.

std_msgs/Header header            # stamp: the exact simulation time of landing
uint32 id                         # particle id
uint32 burst                      # index of the burst that ejected it

geometry_msgs/Point position      # landing point [m]
geometry_msgs/Vector3 velocity    # velocity at impact [m/s]
float64 diameter                  # [m]
float64 mass                      # [kg]
float64 impact_speed              # |velocity| at impact [m/s]
float64 impact_energy             # kinetic energy at impact [J]
float64 distance                  # horizontal distance of the landing point from the vent centre [m]
uint32 n_collisions               # in-flight collisions this particle took part in
float64 t_eject                   # simulation time of its ejection [s]
