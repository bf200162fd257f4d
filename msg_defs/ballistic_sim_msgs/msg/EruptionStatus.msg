# Progress of one simulated eruption, published periodically and once more when it ends.

std_msgs/Header header            # stamp: the simulation time the counts refer to
string scene                      # scene name (or the path it was loaded from)
uint64 seed                       # random seed of the run

uint32 particles_total            # particles in the whole eruption
uint32 airborne                   # particles in flight now
uint32 deposited                  # particles that have landed
uint32 collisions                 # in-flight collisions so far
uint32 bursts_done                # bursts that have happened
uint32 bursts_total               # bursts in the whole eruption
uint64 events                     # events the engine has processed

float64 sim_time                  # simulation time [s], from the first burst
float64 real_time_factor          # simulated seconds per wall-clock second (0 when unknown)
bool finished                     # true once every particle has landed
bool paused                       # true while the publisher is paused
