"""Recording and replay: rosbag2-compatible MCAP files and Rerun logs of eruptions.

`bag` writes MCAP the way rosbag2 does, `offline` fills one straight from the simulation, `reader`
opens any MCAP (also truncated ones) for `info`, replay and conversion, `rerun_export` turns one into
a Rerun recording. The ROS nodes that record and replay over DDS live in `ballistic_sim.ros`.
"""
from __future__ import annotations

import yaml

from ..errors import UserError

COMPRESSIONS = ("zstd", "lz4", "none")  # MCAP chunk compressions (bag.py maps them to mcap's types)
# How a stream carries collisions and deposits: a message per event, or per state tick (ros/topics.py)
EVENTS = ("each", "batched")


class RecordingError(UserError):
    """A recording that cannot be written or read; the message says which file and why."""


RUN_METADATA = "ballistic_sim"  # name of the metadata record that describes the run
# written at close by every writer here: complete "true"/"false", reason, last_time_s (see bag.BagWriter.close)
COMPLETION_METADATA = "completion"


def run_metadata(scene_yaml: str, source: str) -> dict:
    """The `ballistic_sim` record from the resolved scene YAML: name, seed, collision switch, the YAML
    itself and who wrote it (offline, recorder, ...); what `ballistic-sim info` shows."""
    try:
        scene = yaml.safe_load(scene_yaml) or {}
        info = {"scene_name": scene.get("name", ""), "seed": scene.get("seed", ""),
                "collisions": (scene.get("collisions") or {}).get("enabled", "")}
    except (yaml.YAMLError, AttributeError):
        info = {}
    return {**info, "scene_yaml": scene_yaml, "source": source}
