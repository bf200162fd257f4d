"""Recording and replay: rosbag2-compatible MCAP files and Rerun logs of eruptions.

`bag` writes MCAP the way rosbag2 does, `offline` fills one straight from the simulation, `reader`
opens any MCAP (also truncated ones) for `info`, replay and conversion, `rerun_export` turns one into
a Rerun recording. The ROS nodes that record and replay over DDS live in `ballistic_sim.ros`.
"""


class RecordingError(Exception):
    """A recording that cannot be written or read; the message says which file and why."""
