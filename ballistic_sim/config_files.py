"""Where the shipped scenes live: the source tree's config/, or the ROS share folder when installed."""
from __future__ import annotations

from pathlib import Path


def config_dir() -> Path:
    source_tree = Path(__file__).resolve().parents[1] / "config"
    if source_tree.is_dir():
        return source_tree
    try:  # installed by colcon: <prefix>/share/ballistic_sim/config
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory("ballistic_sim")) / "config"
    except Exception:  # noqa: BLE001 - no ament index: fall back to the source layout
        return source_tree


DEFAULT_SCENE = config_dir() / "stromboli_table2.yaml"


def resolve_scene_path(name: str | Path) -> Path:
    """A path as given if it exists, else a shipped scene by name (``stromboli_fig3`` or
    ``hard_cases/grazing``); unknown names are returned unchanged so the loader reports them."""
    path = Path(name)
    if path.exists():
        return path
    for candidate in (config_dir() / path, config_dir() / f"{path}.yaml"):
        if candidate.exists():
            return candidate
    return path
