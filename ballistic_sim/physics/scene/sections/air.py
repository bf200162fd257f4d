"""``air``: drag, atmosphere and wind (``physics/air``); absent or null = vacuum, the paper's exact engine.

Keys and defaults are ``physics.air.config``'s dataclasses; their ranges are checked there (``check``), and
a failure is reported like every scene error, naming the key path. ``drag.table`` is inline
``[[mach, cd], ...]`` rows or a CSV path relative to the scene file (dumped as the rows it held).
"""
from __future__ import annotations

from dataclasses import fields
from pathlib import Path
from typing import Any

from ...air.config import Air, AirError, Atmosphere, Drag, Wind, check as check_air, load_cd_table
from ...schema import OMIT, Section
from ....errors import UserError

PARTS = {"atmosphere": Atmosphere, "drag": Drag, "wind": Wind}
SCHEMA = {**{name: {f.name: None for f in fields(cls)} for name, cls in PARTS.items()}, "tolerance": None}
TEXT_KEYS = {"atmosphere.model", "drag.model"}


def _rows(r, value, path: str, width: int, what: str) -> tuple:
    if not isinstance(value, (list, tuple)):
        raise r.fail(path, f"expected a list of {what} rows; found {value!r}")
    return tuple(r.numbers(row, f"{path}[{k}]", width, what) for k, row in enumerate(value))


def _value(r, name: str, value, path: str, ctx):
    if name in TEXT_KEYS:
        return r.text(value, path)
    if name == "drag.table":
        if value is None or not isinstance(value, str):
            return None if value is None else _rows(r, value, path, 2, "[mach, cd]")
        csv_path = Path(value)
        if not csv_path.is_absolute() and ctx.base_dir is not None:
            csv_path = ctx.base_dir / csv_path
        try:
            return load_cd_table(csv_path)
        except UserError as err:
            raise r.fail(path, str(err)) from None
    if name == "wind.profile":
        return None if value is None else _rows(r, value, path, 3, "[altitude_m, speed, toward_deg]")
    return r.number(value, path)


def read(r, value: Any, ctx) -> Air | None:
    if value is None:  # null = vacuum, so an override can switch air off
        return None
    top = r.fields(value, "air", SCHEMA)
    parts = {}
    for name, cls in PARTS.items():
        part = r.fields(top[name], f"air.{name}", SCHEMA[name]) if name in top else None
        given = {} if part is None else {
            key: _value(r, f"{name}.{key}", part[key], part.at(key), ctx) for key in SCHEMA[name] if key in part}
        parts[name] = cls(**given)
    air = Air(**parts, tolerance=top.get("tolerance", Air.tolerance, r.number))
    try:
        check_air(air)
    except AirError as err:
        raise r.fail(err.path, err.detail) from None
    return air


def dump(air: Air | None, scene) -> Any:
    if air is None:
        return OMIT
    out = {name: {f.name: getattr(getattr(air, name), f.name) for f in fields(cls)} for name, cls in PARTS.items()}
    d, w = out["drag"], out["wind"]
    d["table"] = None if d["table"] is None else [list(map(float, row)) for row in d["table"]]
    w["profile"] = None if w["profile"] is None else [list(map(float, row)) for row in w["profile"]]
    out["tolerance"] = float(air.tolerance)
    return out


SECTION = Section("air", SCHEMA, None, read, dump, None)  # any ground: flat, or a DEM (terrain/flight_landing)
