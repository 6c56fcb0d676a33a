"""Machine files: the presets load; bad files get one-line errors naming field, value, expectation."""

import copy
import re
import tomllib
from importlib import resources

import numpy as np
import pytest

import backhoe
from backhoe import MachineFileError
from backhoe.model.files import MAX_TOML_BYTES


def preset_dict(name="mini-backhoe"):
    text = (resources.files("backhoe.model") / "presets" / f"{name}.toml").read_text()
    return tomllib.loads(text)


def test_preset_is_table_one(mini):
    # Seed paper, Table I
    np.testing.assert_array_equal(mini.a, [1.34658, 0.72296, 0.547])
    np.testing.assert_array_equal(mini.mass, [51.664, 32.450, 22.007])
    np.testing.assert_array_equal(
        mini.com[:, :2], [[0.566861, 0.375865], [0.312503, 0.264238], [0.400734, 0.150509]]
    )
    np.testing.assert_array_equal(mini.inertia[:, 2, 2], [8.809856, 5.875598, 2.343296])
    np.testing.assert_array_equal(mini.gravity, [0.0, -9.81, 0.0])
    st = mini.state("paper-breakout")
    np.testing.assert_allclose(st.q, [0.2618, 5.1569, 6.2832], rtol=1e-14)  # Table I [rad]
    np.testing.assert_allclose(st.qd, [0.3156, 0.2402, 0.3442], rtol=1e-14)  # Table I [rad/s]
    np.testing.assert_allclose(st.qdd, [0.0223, -0.0552, -0.1543], rtol=1e-14)  # Table I [rad/s^2]
    assert st.load.force == 7626.0  # Table I F_r
    assert st.load.digging_angle == pytest.approx(np.radians(75.82))  # Table I rho
    assert st.load.split_angle == pytest.approx(0.1)  # sec. VIII-E, Koivo's 0.1


def test_table_one_pose_inside_limits(mini):
    q = mini.state("paper-breakout").q
    assert np.all(q >= mini.q_limits[:, 0]) and np.all(q <= mini.q_limits[:, 1])


def test_swing_preset_shares_the_planar_links(mini, swing):
    assert swing.n == 4 and swing.joint_names[0] == "swing"
    np.testing.assert_array_equal(swing.a[1:], mini.a)
    np.testing.assert_array_equal(swing.inertia[1:], mini.inertia)


def test_machine_is_immutable(mini):
    with pytest.raises(ValueError):
        mini.mass[0] = 1.0
    with pytest.raises(AttributeError):
        mini.name = "x"


def test_inertia_about_origin_is_shifted_to_the_com():
    data = preset_dict()
    m0 = backhoe.machine_from_dict(data)
    link = data["links"][1]
    c = np.array(link["com"])
    I_o = m0.inertia[1] + link["mass"] * (c @ c * np.eye(3) - np.outer(c, c))  # parallel axes
    link["inertia"] = {
        "about": "origin",
        "Ixx": I_o[0, 0],
        "Iyy": I_o[1, 1],
        "Izz": I_o[2, 2],
        "Ixy": -I_o[0, 1],
        "Ixz": -I_o[0, 2],
        "Iyz": -I_o[1, 2],
    }
    m1 = backhoe.machine_from_dict(data)
    np.testing.assert_allclose(m1.inertia[1], m0.inertia[1], atol=1e-12)
    np.testing.assert_allclose(m1.inertia_about_origin()[1], I_o, atol=1e-12)


def _mutated(path, value):
    data = copy.deepcopy(preset_dict())
    node = data
    for key in path[:-1]:
        node = node[key]
    if value is KeyError:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return data


@pytest.mark.parametrize(
    ("path", "value", "expected"),
    [
        (
            ("links", 0, "mass"),
            -51.664,
            r"`links\[0\]\.mass` = -51.664: Input should be greater than 0",
        ),
        (("links", 1, "mass"), 0.0, r"`links\[1\]\.mass` = 0.0"),
        (("links", 2, "a"), float("nan"), r"`links\[2\]\.a` = nan"),
        (("links", 0, "com"), [0.1, 0.2], r"`links\[0\]\.com`"),
        (("links", 0, "mass"), KeyError, r"`links\[0\]\.mass` is missing"),
        (("links", 0, "colour"), "red", r"`links\[0\]\.colour` is not a known field"),
        (("links", 0, "limits_deg"), [90.0, -35.0], r"lower < upper"),
        (("gravity", "vector"), [0.0, float("inf"), 0.0], r"`gravity\.vector\[1\]` = inf"),
        (("links",), [], r"expected 3 links"),
    ],
)
def test_bad_fields_are_named(path, value, expected):
    with pytest.raises(MachineFileError, match=expected) as info:
        backhoe.machine_from_dict(_mutated(path, value), source="test.toml")
    assert "\n" not in str(info.value)
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize(
    ("inertia", "expected"),
    [
        ({"about": "com", "Ixx": 1.0, "Iyy": 1.0, "Izz": -2.0}, "must be positive"),
        ({"about": "com", "Ixx": 0.1, "Iyy": 0.1, "Izz": 5.0}, "triangle inequality"),
        # Table I's boom Izz read as about the frame origin: the COM inertia would be negative
        (
            {"about": "origin", "Ixx": 8.809856, "Iyy": 8.809856, "Izz": 8.809856},
            "must be positive",
        ),
    ],
)
def test_unphysical_inertia_is_refused(inertia, expected):
    with pytest.raises(MachineFileError, match=rf"links\[0\]\.inertia.*{expected}"):
        backhoe.machine_from_dict(_mutated(("links", 0, "inertia"), inertia), source="test.toml")


def test_state_of_wrong_length():
    data = _mutated(("states", "paper-breakout", "q_deg"), [1.0, 2.0])
    with pytest.raises(MachineFileError, match=r"states\.paper-breakout\.q_deg: expected 3 values"):
        backhoe.machine_from_dict(data, source="test.toml")


def test_missing_and_malformed_files(tmp_path):
    with pytest.raises(MachineFileError, match="neither a built-in preset"):
        backhoe.load_machine(tmp_path / "absent.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("name = [unclosed\n")
    with pytest.raises(MachineFileError, match="not valid TOML"):
        backhoe.load_machine(bad)


def test_unknown_state(mini):
    with pytest.raises(MachineFileError, match="state 'nope'.*paper-breakout"):
        mini.state("nope")


# ---- strict numbers and physical sanity at load ------------------------------------------


@pytest.mark.parametrize(
    ("path", "value", "expected"),
    [
        # strict types: a boolean or a numeric string is not a number
        (("links", 0, "mass"), True, r"`links\[0\]\.mass` = True: Input should be a valid number"),
        (("links", 0, "a"), "1.3", r"`links\[0\]\.a` = '1\.3': Input should be a valid number"),
        (("gravity", "vector"), [0, "-9.81", 0], r"`gravity\.vector\[1\]` = '-9\.81'"),
        (("hydraulics", "boom", "count"), 1.0, r"`hydraulics\.boom\.count` = 1\.0"),
        # nonsense accepted before
        (("links", 1, "a"), 0.0, r"links\[1\]\.a \(arm\) = 0\.0: expected a length > 0 m"),
        (("links", 2, "limits_deg"), [215.0, float("inf")], r"`links\[2\]\.limits_deg\[1\]` = inf"),
        (("links", 0, "limits_deg"), [-35.0, 1e6], r"less than or equal to 720"),
        (("links", 0, "mass"), 1e300, r"less than or equal to 1000000"),
        (("links", 0, "a"), 1e200, r"less than or equal to 100"),
        (("hydraulics", "boom", "bore"), 1e200, r"`hydraulics\.boom\.bore` = 1e\+200"),
        (("hydraulics", "boom", "bore"), 1e-300, r"greater than or equal to 0\.001"),
        (("hydraulics", "arm", "relief_pressure_mpa"), 1e12, r"less than or equal to 100"),
        (("hydraulics", "arm", "relief_pressure_mpa"), 1e-9, r"greater than or equal to 0\.1"),
        (
            ("hydraulics", "tooth_length"),
            0.6,
            r"tooth_length` = 0\.6: expected less than the bucket",
        ),
        (
            ("states", "paper-breakout", "q_deg"),
            [15.0, 100.0, 360.0],
            r"states\.paper-breakout\.q_deg\[1\] = 100\.0: expected within links\[1\]\.limits_deg",
        ),
    ],
)
def test_strict_and_plausible_fields(path, value, expected):
    with pytest.raises(MachineFileError, match=expected) as info:
        backhoe.machine_from_dict(_mutated(path, value), source="test.toml")
    msg = str(info.value)
    assert "\n" not in msg and len(msg) < 300 and msg.startswith("test.toml: ")


def test_integers_are_numbers():
    m = backhoe.machine_from_dict(_mutated(("links", 0, "mass"), 52), source="test.toml")
    assert m.mass[0] == 52.0


def test_states_within_limits_up_to_whole_turns():
    # -65 deg is the arm's 295 deg a turn earlier (limits [180, 315] deg): the same pose
    m = backhoe.machine_from_dict(
        _mutated(("states", "paper-breakout", "q_deg"), [15.0, -65.0, 360.0]), source="test.toml"
    )
    assert m.state("paper-breakout").q[1] == pytest.approx(np.radians(-65.0))


def test_cross_field_errors_do_not_echo_the_file():
    # a model-level check (states vs links) used to print the whole file as the "value"
    with pytest.raises(MachineFileError) as info:
        backhoe.machine_from_dict(
            _mutated(("states", "paper-breakout", "q_deg"), []), source="t.toml"
        )
    assert str(info.value) == (
        "t.toml: states.paper-breakout.q_deg: expected 3 values (one per joint); got 0"
    )


def test_long_values_are_shortened():
    with pytest.raises(MachineFileError) as info:
        backhoe.machine_from_dict(_mutated(("links", 0, "mass"), "x\n" * 10_000), source="t.toml")
    msg = str(info.value)
    assert "\n" not in msg and len(msg) < 200 and "..." in msg


def test_unreadable_paths_are_one_line(tmp_path):
    for path, fragment in [
        ("/dev/zero", "got a character device"),
        (str(tmp_path), "got a directory"),
        ("d/" * 3000, "cannot be read (File name too long)"),
    ]:
        with pytest.raises(MachineFileError, match=re.escape(fragment)) as info:
            backhoe.load_machine(path)
        assert len(str(info.value)) < 200
    big = tmp_path / "big.toml"
    big.write_bytes(b"#" * (MAX_TOML_BYTES + 1))
    with pytest.raises(MachineFileError, match="must be at most 1048576 bytes"):
        backhoe.load_machine(big)
    binary = tmp_path / "bin.toml"
    binary.write_bytes(bytes(range(256)))
    with pytest.raises(MachineFileError, match="not UTF-8 text"):
        backhoe.load_machine(binary)
