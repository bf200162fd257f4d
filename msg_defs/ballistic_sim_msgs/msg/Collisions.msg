# The collisions of one stretch of an eruption, in time order: what /eruption/collisions carries one
# message per collision, batched for streams of many bombs (the node's events:=batched).

std_msgs/Header header            # stamp: the state tick the batch is published at (every collision
                                  # in it happened after the previous tick and at or before this one)
Collision[] collisions            # each with its own header: stamp = its exact time of contact
