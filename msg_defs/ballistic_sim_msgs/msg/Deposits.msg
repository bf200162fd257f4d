# The landings of one stretch of an eruption, in time order: what /eruption/deposits carries one
# message per landing, batched for streams of many bombs (the node's events:=batched).

std_msgs/Header header            # stamp: the state tick the batch is published at (every landing
                                  # in it happened after the previous tick and at or before this one)
Deposit[] deposits                # each with its own header: stamp = its exact time of landing
