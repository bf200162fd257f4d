"""The interface package ballistic_sim_msgs (msg_defs/), as `make msgs` builds it into the .venv:
the four messages import with nothing sourced, have the fields the nodes fill in, survive
serialisation and travel through rclpy; its package files are what a Jazzy workspace needs."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest
from ros_probe import round_trip

ROOT = Path(__file__).resolve().parents[1]
PKG_DIR = ROOT / "msg_defs" / "ballistic_sim_msgs"

try:
    from ballistic_sim_msgs.msg import (Burst, Collision, Collisions, Deposit, Deposits, EruptionStatus, TrackPoint,
                                        Tracks)
except ImportError as exc:  # a failure, not a skip: the set-up is meant to build them
    pytest.fail(f"ballistic_sim_msgs is not installed in {sys.prefix} ({exc}); run `make msgs`",
                pytrace=False)

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Vector3
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import Header

# Field name -> ROS type, in declaration order, as rosidl reports them (float64 is "double").
EXPECTED_FIELDS = {
    Burst: {
        "header": "std_msgs/Header", "burst": "uint32", "ids": "sequence<uint32>",
        "positions": "sequence<geometry_msgs/Point>", "velocities": "sequence<geometry_msgs/Vector3>",
        "diameters": "sequence<double>", "densities": "sequence<double>", "masses": "sequence<double>",
    },
    Collision: {
        "header": "std_msgs/Header", "i": "uint32", "j": "uint32",
        "point": "geometry_msgs/Point", "normal": "geometry_msgs/Vector3",
        "normal_speed": "double", "energy_lost": "double", "restitution": "double",
        "same_burst": "boolean",
        "velocity_before_i": "geometry_msgs/Vector3", "velocity_before_j": "geometry_msgs/Vector3",
        "velocity_after_i": "geometry_msgs/Vector3", "velocity_after_j": "geometry_msgs/Vector3",
    },
    Deposit: {
        "header": "std_msgs/Header", "id": "uint32", "burst": "uint32",
        "position": "geometry_msgs/Point", "velocity": "geometry_msgs/Vector3",
        "diameter": "double", "mass": "double", "impact_speed": "double", "impact_energy": "double",
        "distance": "double", "n_collisions": "uint32", "t_eject": "double",
    },
    EruptionStatus: {
        "header": "std_msgs/Header", "scene": "string", "seed": "uint64",
        "particles_total": "uint32", "airborne": "uint32", "deposited": "uint32",
        "collisions": "uint32", "bursts_done": "uint32", "bursts_total": "uint32", "events": "uint64",
        "sim_time": "double", "real_time_factor": "double", "finished": "boolean", "paused": "boolean",
    },
    TrackPoint: {
        "track_id": "int64", "u": "double", "v": "double", "temperature": "float", "apparent_diameter": "float",
    },
    Tracks: {"header": "std_msgs/Header", "points": "sequence<ballistic_sim_msgs/TrackPoint>"},
    Collisions: {"header": "std_msgs/Header", "collisions": "sequence<ballistic_sim_msgs/Collision>"},
    Deposits: {"header": "std_msgs/Header", "deposits": "sequence<ballistic_sim_msgs/Deposit>"},
}


def header(t: float, frame: str = "vent") -> Header:
    sec = int(t)
    return Header(stamp=Time(sec=sec, nanosec=round((t - sec) * 1e9)), frame_id=frame)


def sample_collision() -> Collision:
    return Collision(
        header=header(12.25), i=4, j=17,
        point=Point(x=1.5, y=-2.0, z=310.0), normal=Vector3(x=0.6, y=0.0, z=0.8),
        normal_speed=3.25, energy_lost=1234.5, restitution=0.9, same_burst=True,
        velocity_before_i=Vector3(x=1.0, y=2.0, z=3.0), velocity_before_j=Vector3(x=-1.0, y=0.0, z=2.0),
        velocity_after_i=Vector3(x=0.5, y=2.0, z=2.0), velocity_after_j=Vector3(x=-0.5, y=0.0, z=3.0),
    )


def sample_messages():
    burst = Burst(
        header=header(0.125), burst=2, ids=[7, 8, 9],
        positions=[Point(x=0.1 * k, y=0.0, z=0.0) for k in range(3)],
        velocities=[Vector3(x=10.0, y=20.0 * k, z=150.0) for k in range(3)],
        diameters=[0.5, 0.75, 1.0], densities=[2500.0, 2600.0, 2700.0], masses=[163.6, 574.4, 1413.7],
    )
    deposit = Deposit(
        header=header(25.5), id=8, burst=2, position=Point(x=400.0, y=-30.0, z=0.0),
        velocity=Vector3(x=9.0, y=-1.0, z=-140.0), diameter=0.75, mass=574.4, impact_speed=140.3,
        impact_energy=5.65e6, distance=401.1, n_collisions=3, t_eject=0.125,
    )
    status = EruptionStatus(
        header=header(25.5), scene="stromboli_table2", seed=2**40 + 3, particles_total=1000,
        airborne=120, deposited=880, collisions=57, bursts_done=10, bursts_total=10, events=2**33,
        sim_time=25.5, real_time_factor=4.5, finished=False, paused=True,
    )
    tracks = Tracks(header=header(3.5, "thermal_optical"), points=[
        TrackPoint(track_id=4, u=320.25, v=101.5, temperature=1021.5, apparent_diameter=2.5),
        TrackPoint(track_id=9, u=12.0, v=470.75, temperature=300.25, apparent_diameter=0.5)])
    collisions = Collisions(header=header(12.26), collisions=[sample_collision(), sample_collision()])
    deposits = Deposits(header=header(25.5), deposits=[deposit])
    return [burst, sample_collision(), deposit, status, tracks, collisions, deposits]


@pytest.mark.parametrize("cls", list(EXPECTED_FIELDS), ids=lambda c: c.__name__)
def test_fields_and_types(cls):
    assert cls.__module__.startswith("ballistic_sim_msgs.msg")
    assert list(cls.get_fields_and_field_types().items()) == list(EXPECTED_FIELDS[cls].items())


@pytest.mark.parametrize("msg", sample_messages(), ids=lambda m: type(m).__name__)
def test_serialisation_round_trip(msg):
    data = serialize_message(msg)
    back = deserialize_message(data, type(msg))
    assert back == msg
    assert back is not msg
    # The stamp carries the exact simulation time (to the nanosecond), not a rounded one.
    assert (back.header.stamp.sec, back.header.stamp.nanosec) == (msg.header.stamp.sec,
                                                                  msg.header.stamp.nanosec)


def test_round_trip_notices_a_change():
    # Guards the test above: equality compares field values, so a different message is not equal.
    msg = sample_collision()
    back = deserialize_message(serialize_message(msg), Collision)
    back.velocity_after_j.z += 1.0
    assert back != msg


def test_typed_fields_reject_wrong_values():
    # Jazzy checks field values only when asked (check_fields=True or ROS_PYTHON_CHECK_FIELDS=1).
    with pytest.raises((AssertionError, OverflowError)):
        Burst().ids = [-1]  # uint32[]: array('I') refuses it anyway
    with pytest.raises(AssertionError):
        Deposit(check_fields=True).n_collisions = -1  # uint32
    with pytest.raises(AssertionError):
        Collision(check_fields=True).same_burst = 1  # bool, not int
    with pytest.raises(AssertionError):
        EruptionStatus(check_fields=True).seed = 2**64  # uint64


def test_collision_is_published_and_received():
    sent = sample_collision()
    received = round_trip(Collision, sent, "msgs_probe")
    assert received, "no Collision message arrived"
    assert received[0] == sent


def test_messages_import_with_nothing_sourced(tmp_path):
    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path)}
    code = ("from ballistic_sim_msgs.msg import Burst, Collision, Deposit, EruptionStatus; "
            "import ballistic_sim_msgs; print(ballistic_sim_msgs.__file__)")
    result = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stderr
    # Installed into the venv's own prefix, not picked up from some other place.
    assert Path(result.stdout.strip()).resolve().is_relative_to(Path(sys.prefix).resolve())


def test_package_xml_is_a_valid_interface_package():
    from catkin_pkg.package import parse_package

    package = parse_package(str(PKG_DIR / "package.xml"))
    package.validate()  # rejects, among others, a maintainer without a valid e-mail
    assert package.name == "ballistic_sim_msgs"
    assert package.package_format == 3
    assert package.get_build_type() == "ament_cmake"
    assert {d.name for d in package.buildtool_depends} >= {"ament_cmake", "rosidl_default_generators"}
    assert "rosidl_default_runtime" in {d.name for d in package.exec_depends}
    assert {d.name for d in package.build_depends} >= {"std_msgs", "geometry_msgs"}
    assert {d.name for d in package.exec_depends} >= {"std_msgs", "geometry_msgs"}
    assert [g.name for g in package.member_of_groups] == ["rosidl_interface_packages"]


def test_cmakelists_generates_every_message_file():
    cmake = (PKG_DIR / "CMakeLists.txt").read_text()
    listed = set(re.findall(r'"(msg/[A-Za-z0-9]+\.msg)"', cmake))
    on_disk = {f"msg/{p.name}" for p in (PKG_DIR / "msg").glob("*.msg")}
    assert listed == on_disk == {f"msg/{c.__name__}.msg" for c in EXPECTED_FIELDS}
    assert re.search(r"DEPENDENCIES\s+std_msgs\s+geometry_msgs", cmake)
