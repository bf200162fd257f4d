# The track points of one thermal frame (observed or simulated).

std_msgs/Header header            # stamp: the frame time; frame_id: the camera's optical frame
TrackPoint[] points
