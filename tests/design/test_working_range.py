"""ISO 7135 working range (issue 13 sec. 4): the optimiser against brute-force sampling of the
strokes, a machine whose optima are straight links (sums of link lengths), the envelope against
every sampled tip point, a carrier against none, and the `range` command.

Definitions: ISO 7135:2009 (hydraulic excavators, terminology and commercial specifications)
and SAE J1193 (nomenclature and dimensions for hydraulic excavators), as read in
the docstring of backhoe.design.envelope (the module).
"""

import importlib.util
import json
import re
from pathlib import Path

import numpy as np
import pytest
from helpers import preset_data, preset_text, run_cli

import backhoe
from backhoe.design import DIMENSIONS, working_range
from backhoe.errors import BackhoeError, InputError
from backhoe.hydraulics.api import joint_limits
from backhoe.hydraulics.pins import PIN_NAMES, pin_positions
from backhoe.kinematics import tip_position

# A representative carrier for the test machines (not a source: any values with the swing axis
# behind the boom foot and the ground below it do)
CARRIER = {"swing_axis_x": -0.35, "ground_y": -0.75, "kind": "crawler", "track_gauge": 0.98,
           "tumbler_length": 1.2, "upper": {"mass": 1100.0, "com": [-0.6, 0.0]},
           "undercarriage": {"mass": 500.0, "com": [-0.35, -0.55]}}  # fmt: skip
CARRIER_TOML = """
[carrier]
swing_axis_x = -0.35
ground_y = -0.75
kind = "crawler"
track_gauge = 0.98
tumbler_length = 1.2
upper = { mass = 1100.0, com = [-0.6, 0.0] }
undercarriage = { mass = 500.0, com = [-0.35, -0.55] }
"""
SAMPLES = 256  # the default
ROOT = Path(__file__).parents[2]


def _machine(carrier=True, name="mini-backhoe"):
    data = preset_data(name)
    data.pop("carrier", None)
    if carrier:
        data["carrier"] = CARRIER
    return backhoe.machine_from_dict(data, source=f"{name} + test carrier")


@pytest.fixture(scope="module")
def with_carrier():
    m = _machine()
    return m, working_range(m)


@pytest.fixture(scope="module")
def without_carrier():
    m = _machine(carrier=False)
    return m, working_range(m)


def _planar_box(m):
    return joint_limits(m)[m.n - 3 :]


def _tips(m, th):
    """Tooth tip (N, 2) by the forward kinematics (3-DOF: the base frame is the plane frame)."""
    assert m.n == 3
    return tip_position(m, th)[:, :2]


@pytest.fixture(scope="module")
def dense(with_carrier):
    """The tip over an 81-point-per-joint grid of the strokes: (planar box, count, tips)."""
    m, _ = with_carrier
    box = _planar_box(m)
    return box, 81, _tips(m, _grid(box, 81))


def _grid(box, count):
    axes = [np.linspace(lo, hi, count) for lo, hi in box]
    return np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, len(box))


def _lipschitz(m, box, count):
    """How far the tip can be from the nearest grid point's tip [m]: joint j moves the tip at
    most (step_j / 2) times its distance to the tip, at most the sum of the links after it."""
    a = np.asarray(m.a[m.n - 3 :])
    reach = np.cumsum(a[::-1])[::-1]
    step = np.diff(box, axis=1)[:, 0] / (count - 1)
    return float(np.sum(step / 2 * reach))


def _sagitta(m, samples):
    """Largest gap between an arc of the envelope and its chords [m] (r dq^2 / 8)."""
    span = np.diff(_planar_box(m), axis=1).max()
    return float(np.sum(m.a[m.n - 3 :]) * (span / (samples - 1)) ** 2 / 8)


# --- the optimiser against brute force -------------------------------------------------------


@pytest.mark.parametrize(
    "key, value",
    [
        ("max_digging_reach", lambda t, o: t[:, 0] - o[0]),
        ("max_digging_depth", lambda t, o: o[1] - t[:, 1]),
        ("max_cutting_height", lambda t, o: t[:, 1] - o[1]),
    ],
)
def test_dense_grid_never_beats_the_optimiser(with_carrier, dense, key, value):
    m, wr = with_carrier
    box, count, tips = dense
    best = value(tips, wr.origin).max()
    d = wr.dimensions[key]
    assert best <= d.value + 1e-9
    assert d.value - best <= _lipschitz(m, box, count)
    # the pose gives the value, inside the strokes
    assert value(_tips(m, d.q[None, m.n - 3 :]), wr.origin)[0] == pytest.approx(d.value, abs=1e-12)
    assert np.all(d.q >= joint_limits(m)[:, 0]) and np.all(d.q <= joint_limits(m)[:, 1])


def _absolute_grid(m, j, count):
    """Poses with link j (1 arm, 2 bucket) pointing straight down, sampled over the others."""
    box = _planar_box(m)
    free = [i for i in range(3) if i != j]
    th = np.zeros((count**2, 3))
    th[:, free] = _grid(box[free], count)
    # absolute angle of link j = sum of the angles up to it (theta offsets are 0 in the preset)
    assert np.allclose(m.theta_offset, 0)
    th[:, j] = -np.pi / 2 - th[:, :j].sum(1)
    lo, hi = box[j]
    th[:, j] += 2 * np.pi * np.ceil((lo - th[:, j]) / (2 * np.pi))
    return th[th[:, j] <= hi], box[free]


@pytest.mark.parametrize("key, j, sign", [("max_vertical_wall_depth", 1, -1),
                                          ("max_dump_height", 2, 1)])  # fmt: skip
def test_vertical_link_dimensions_against_brute_force(with_carrier, key, j, sign):
    m, wr = with_carrier
    count = 401
    th, box = _absolute_grid(m, j, count)
    best = (sign * (_tips(m, th)[:, 1] - wr.origin[1])).max()
    d = wr.dimensions[key]
    assert best <= d.value + 1e-9
    # joint j follows the joints before it, so only the two free joints' links move the tip
    a = np.delete(np.asarray(m.a), j)
    assert d.value - best <= np.sum(np.diff(box, axis=1)[:, 0] / (count - 1) / 2 * a)
    # the pose has link j vertical, pointing down
    p = pin_positions(m, d.q)
    start, end = ("arm_pin", "bucket_pivot") if j == 1 else ("bucket_pivot", "tooth_tip")
    v = p[end] - p[start]
    assert v[0] == pytest.approx(0, abs=1e-9) and v[1] < 0


def test_reach_at_ground_against_brute_force(with_carrier, dense):
    m, wr = with_carrier
    box, count, tips = dense
    d = wr.dimensions["reach_at_ground"]
    assert d.point[1] == pytest.approx(CARRIER["ground_y"], abs=1e-9)
    band = 0.01  # m: grid tips this close to the ground
    near = np.abs(tips[:, 1] - CARRIER["ground_y"]) < band
    # near the ground the envelope is the arc about the boom foot, |dx/dy| = |y/x| < 1
    assert tips[near, 0].max() - wr.origin[0] <= d.value + band
    assert d.value <= wr.dimensions["max_digging_reach"].value


def test_front_swing_radius_against_brute_force(with_carrier):
    m, wr = with_carrier
    box, count = _planar_box(m), 31
    th = _grid(box, count)
    q = np.zeros((len(th), m.n))
    q[:, m.n - 3 :] = th
    P = np.stack([pin_positions(m, q)[n] for n in PIN_NAMES], 1)
    above = np.all(P[..., 1] >= CARRIER["ground_y"], axis=1)
    radius = np.abs(P[..., 0] - CARRIER["swing_axis_x"]).max(1)[above]
    d = wr.dimensions["min_front_swing_radius"]
    assert d.value <= radius.min() + 1e-9
    assert radius.min() - d.value <= _lipschitz(m, box, count)
    assert d.point_name in PIN_NAMES
    assert abs(d.point[0] - CARRIER["swing_axis_x"]) == pytest.approx(d.value, abs=1e-12)


# --- a machine whose optima are straight links -----------------------------------------------


def _straight_machine(carrier=True):
    """Table I's links with the synthetic cylinders (tests/helpers.py), the arm cylinder's
    retracted length and the file's arm and bucket limits opened so that the strokes allow
    boom 0 and 90 deg, arm 0 and bucket 0 (each link in line with the one before)."""
    data = preset_data(hydraulics="synthetic")
    data["links"][1]["limits_deg"] = [-170.0, 20.0]
    data["links"][2]["limits_deg"] = [-150.0, 60.0]
    data["hydraulics"]["arm"]["length_min"] = 0.735  # m: the arm is straight at 0.738 m
    if carrier:
        data["carrier"] = CARRIER
    return backhoe.machine_from_dict(data, source="straight-links test machine")


def test_straight_links_give_sums_of_link_lengths():
    m = _straight_machine()
    lim = joint_limits(m)
    assert lim[0, 0] < 0 < np.pi / 2 < lim[0, 1] and lim[1, 0] < 0 < lim[1, 1]
    assert lim[2, 0] < 0 < lim[2, 1]
    wr = working_range(m)
    d = wr.dimensions
    a1, a2, a3 = m.a  # Table I: 1.34658, 0.72296, 0.547 m
    total = a1 + a2 + a3
    x0, y0 = CARRIER["swing_axis_x"], CARRIER["ground_y"]
    # all links straight and level: the sum of the link lengths plus the swing axis offset
    assert d["max_digging_reach"].value == pytest.approx(total - x0, abs=1e-9)
    assert np.degrees(d["max_digging_reach"].q) == pytest.approx([0, 0, 0], abs=1e-4)
    # straight and vertical (the boom reaches 90 deg)
    assert d["max_cutting_height"].value == pytest.approx(total - y0, abs=1e-9)
    # straight, tip on the ground: the hypotenuse of the chain over the ground's depth
    assert d["reach_at_ground"].value == pytest.approx(np.sqrt(total**2 - y0**2) - x0, abs=1e-9)
    # the boom at its lowest, arm and bucket hanging straight down: each term at its maximum
    depth = a1 * np.sin(-lim[0, 0]) + a2 + a3 + y0
    assert d["max_digging_depth"].value == pytest.approx(depth, abs=1e-9)
    assert d["max_vertical_wall_depth"].value == pytest.approx(depth, abs=1e-9)


# --- with and without a carrier --------------------------------------------------------------


def test_carrier_moves_the_reference_not_the_poses(with_carrier, without_carrier):
    (_, w), (_, wo) = with_carrier, without_carrier
    assert w.has_carrier and not wo.has_carrier
    shift = {"max_digging_reach": -CARRIER["swing_axis_x"], "max_digging_depth": CARRIER["ground_y"],
             "max_vertical_wall_depth": CARRIER["ground_y"], "max_cutting_height": -CARRIER["ground_y"],
             "max_dump_height": -CARRIER["ground_y"]}  # fmt: skip
    for key, s in shift.items():
        assert w.dimensions[key].value == pytest.approx(wo.dimensions[key].value + s, abs=1e-9)
        np.testing.assert_allclose(w.dimensions[key].point, wo.dimensions[key].point, atol=1e-6)
    for key in ("reach_at_ground", "min_front_swing_radius"):
        d = wo.dimensions[key]
        assert d.value is None and d.q is None and "[carrier]" in d.note
        assert w.dimensions[key].value > 0
    assert "boom foot pin" in wo.measured_from["reach"]
    assert w.measured_from == {"reach": "swing axis", "height": "ground"}
    assert set(w.dimensions) == set(DIMENSIONS)


def test_swing_machine_has_the_same_range():
    """mini-backhoe-swing has the 3-DOF preset's links in its digging plane (gravity -z) and
    the same carrier: the same dimensions, the swing at 0 in every pose."""
    flat = working_range(backhoe.load_machine("mini-backhoe"))
    m = backhoe.load_machine("mini-backhoe-swing")
    wr = working_range(m)
    for key, d in wr.dimensions.items():
        if d.value is not None:
            assert d.value == pytest.approx(flat.dimensions[key].value, abs=1e-7), key
            assert d.q[0] == 0.0
    np.testing.assert_allclose(wr.outline, flat.outline, atol=1e-9)


# --- the envelope ------------------------------------------------------------------------------


def _inside(poly, pts):
    """Point-in-polygon (poly (M, 2), not closed; pts (N, 2)) by matplotlib's Path."""
    from matplotlib.path import Path

    return Path(np.vstack([poly, poly[:1]]), closed=True).contains_points(pts)


def _distance(poly, pts):
    """Distance (N,) from each point to the polygon's boundary."""
    a, b = poly, np.roll(poly, -1, axis=0)
    ab = b - a
    t = np.clip(np.einsum("nmk,mk->nm", pts[:, None] - a, ab) / np.sum(ab**2, 1), 0, 1)
    near = a + t[..., None] * ab
    return np.linalg.norm(pts[:, None] - near, axis=-1).min(1)


def test_envelope_contains_every_sampled_tip(with_carrier, dense):
    m, wr = with_carrier
    rng = np.random.default_rng(7)
    box = _planar_box(m)
    th = np.vstack([_grid(box, 31), rng.uniform(box[:, 0], box[:, 1], (20000, 3))])
    tips = _tips(m, th)
    out = ~_inside(wr.outline, tips)
    # a sampled tip may only lie outside by the chords' gap to their arcs (grid faces lie on
    # the boundary)
    if np.any(out):
        assert _distance(wr.outline, tips[out]).max() <= _sagitta(m, SAMPLES) + 1e-9
    # and the envelope is no larger than the samples: each vertex is near a sampled tip
    _, count, grid_tips = dense
    gap = np.array([np.linalg.norm(grid_tips - v, axis=1).min() for v in wr.outline[::25]])
    assert gap.max() <= _lipschitz(m, box, count)


def test_envelope_with_straight_poses_inside_the_strokes():
    """Strokes that allow the arm and the bucket in line with the link before them: the arcs
    where the chain loses rank inside the box (module docstring) bound the envelope too."""
    m = _straight_machine()
    wr = working_range(m)
    box = _planar_box(m)
    th = np.random.default_rng(3).uniform(box[:, 0], box[:, 1], (20000, 3))
    tips = _tips(m, np.vstack([th, _grid(box, 21)]))
    out = ~_inside(wr.outline, tips)
    if np.any(out):
        assert _distance(wr.outline, tips[out]).max() <= _sagitta(m, SAMPLES) + 1e-9
    # the fully straight chain is on the outline: its farthest point from the boom foot
    assert np.linalg.norm(wr.outline, axis=1).max() == pytest.approx(np.sum(m.a), abs=1e-9)


def test_envelope_vertices_are_reachable_and_the_polygon_is_ccw(with_carrier):
    m, wr = with_carrier
    lim = joint_limits(m)
    assert np.all(wr.outline_q >= lim[:, 0] - 1e-12) and np.all(wr.outline_q <= lim[:, 1] + 1e-12)
    tips = pin_positions(m, wr.outline_q)["tooth_tip"]
    # arc samples exactly, arc crossings on a chord (within the sagitta)
    assert np.abs(tips - wr.outline).max() <= _sagitta(m, SAMPLES) + 1e-9
    x, y = wr.outline.T
    assert 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) > 0  # counter-clockwise
    assert len(np.unique(wr.outline.round(12), axis=0)) == len(wr.outline)  # simple cycle


def test_envelope_extremes_agree_with_the_optimiser(with_carrier):
    """Two algorithms: the arrangement's outer face and the grid-plus-optimiser."""
    m, wr = with_carrier
    tol = _sagitta(m, SAMPLES) + 1e-9
    x0, y0 = wr.origin
    d = wr.dimensions
    assert wr.outline[:, 0].max() - x0 == pytest.approx(d["max_digging_reach"].value, abs=tol)
    assert y0 - wr.outline[:, 1].min() == pytest.approx(d["max_digging_depth"].value, abs=tol)
    assert wr.outline[:, 1].max() - y0 == pytest.approx(d["max_cutting_height"].value, abs=tol)
    # the farthest crossing of the outline with the ground line
    a, b = wr.outline, np.roll(wr.outline, -1, axis=0)
    cross = (a[:, 1] - y0) * (b[:, 1] - y0) <= 0
    t = (y0 - a[cross, 1]) / (b[cross, 1] - a[cross, 1])
    far = (a[cross, 0] + t * (b[cross, 0] - a[cross, 0])).max() - x0
    assert far == pytest.approx(d["reach_at_ground"].value, abs=10 * tol)


# --- errors, JSON, the command -----------------------------------------------------------------


def test_errors_name_what_is_wrong():
    with pytest.raises(BackhoeError, match="hydraulics"):
        working_range(backhoe.machine_from_dict(preset_data(hydraulics=None)))
    data = preset_data()
    data["gravity"]["vector"] = [-9.81, 0.0, 0.0]
    with pytest.raises(InputError, match="gravity along -y"):
        working_range(backhoe.machine_from_dict(data))
    with pytest.raises(InputError, match="`samples`"):
        working_range(_machine(), samples=3)


def test_as_dict_is_json_with_units(with_carrier):
    _, wr = with_carrier
    out = json.loads(json.dumps(wr.as_dict(outline=True), allow_nan=False))
    assert out["units"]["value"] == "m" and out["units"]["q_deg"] == "deg"
    d = out["dimensions"]["max_digging_reach"]
    assert d["q_deg"] == pytest.approx(np.degrees(d["q"]).tolist())
    assert len(out["outline"]) == len(wr.outline)
    assert "outline" not in wr.as_dict()


def test_range_command(capsys, tmp_path, with_carrier):
    _, wr = with_carrier
    path = tmp_path / "with-carrier.toml"
    # the preset's own [carrier] replaced by the test's
    text = re.sub(r"\n\[carrier\]\n.*?(?=\n\[)", "\n", preset_text(), flags=re.S)
    path.write_text(text + CARRIER_TOML)
    code, out, _ = run_cli(capsys, "range", "--machine", str(path), "--json")
    assert code == 0
    got = json.loads(out)
    for key, d in wr.dimensions.items():
        assert got["dimensions"][key]["value"] == pytest.approx(d.value, abs=1e-9)
    code, out, _ = run_cli(capsys, "range", "--machine", str(path), "--out", str(tmp_path / "o"))
    assert code == 0 and "maximum digging reach" in out and "swing axis" in out
    assert f"{wr.dimensions['max_digging_reach'].value:.3f}" in out
    # the table's points are in {k}; its last line says where the swing axis is, and reach A is
    # the tip's x from there
    x0 = float(re.search(r"swing axis is at x = (-?[\d.]+) m", out).group(1))
    tip_x = wr.dimensions["max_digging_reach"].point[0]
    assert tip_x - x0 == pytest.approx(wr.dimensions["max_digging_reach"].value, abs=1e-3)
    assert (tmp_path / "o" / "working-range.png").stat().st_size > 20_000
    csv = np.loadtxt(tmp_path / "o" / "working-range-outline.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(csv[:, :2], wr.outline, atol=1e-12)
    code, out, err = run_cli(capsys, "range", "--machine", str(tmp_path / "missing.toml"))
    assert code == 2 and err.startswith("backhoe: error:") and "Traceback" not in err


def test_pin_table_machine_has_the_presets_range():
    """docs/examples/mini-backhoe-pins.toml is the preset drawn as a pin table (issue 13 sec. 1),
    carrier included."""
    preset = working_range(backhoe.load_machine("mini-backhoe"))
    wr = working_range(backhoe.load_machine(str(ROOT / "docs/examples/mini-backhoe-pins.toml")))
    for key, d in wr.dimensions.items():
        if d.value is not None:
            assert d.value == pytest.approx(preset.dimensions[key].value, abs=1e-7), key


def test_design_md_quotes_the_script(tmp_path):
    """Every row and statement docs/figures/make_working_range_figure.py makes is in the page,
    and the script writes the figure the page shows."""
    spec = importlib.util.spec_from_file_location(
        "make_working_range_figure", ROOT / "docs" / "figures" / "make_working_range_figure.py"
    )
    fig = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(fig)
    page = (ROOT / "docs" / "design.md").read_text()
    text = " ".join(page.split()).lower()
    _, wr = fig.compute()
    for row in fig.table_rows(wr):
        assert row in page, row
    for sentence in fig.statements(wr):
        assert " ".join(sentence.split()).lower() in text, sentence
    assert "figures/mini-backhoe-working-range.png" in page
    fig.main(["--out", str(tmp_path / "wr.png")])
    assert (tmp_path / "wr.png").stat().st_size > 20_000


def test_sweep_metrics_are_the_dimensions(with_carrier, without_carrier):
    """Each dimension is a sweep metric (backhoe.design.sweep.METRICS); one without the
    carrier it needs fails its design with the reason instead of giving a number."""
    from backhoe.design import METRICS

    (m, wr), (flat, _) = with_carrier, without_carrier
    for key, d in wr.dimensions.items():
        assert METRICS[key].compute(m) == {key: pytest.approx(d.value, abs=1e-12)}
        assert METRICS[key].unit == "m"
    with pytest.raises(InputError, match=r"reach_at_ground.*\[carrier\]"):
        METRICS["reach_at_ground"].compute(flat)
    empty = working_range(m, envelope=False)
    assert empty.outline.shape == (0, 2) and empty.outline_q.shape == (0, m.n)
