"""Regression tests of issue 23's hostile findings: each input once crashed, hung or was misread.

Every bad input must end in one line ``error: <field>: <problem>`` and exit status 2 (no
traceback), through the CLI and the Python API alike.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from parkplan.cli import main
from parkplan.geometry.vehicle import Vehicle
from parkplan.world.lots import perpendicular_lot
from parkplan.world.scenario import (
    MAX_COORDINATE,
    MAX_EXTENT,
    MAX_OBSTACLES,
    MAX_VERTICES,
    Scenario,
    ScenarioError,
    load_scenario,
    scenario_from_dict,
)
from parkplan.world.tpcap import TpcapError, read_tpcap_case


def _run(*args: str):
    return CliRunner().invoke(main, list(args))


def _one_line_error(result, field: str) -> str:
    """The run failed with exit 2 and one ``error: field: ...`` line, no traceback."""
    assert result.exit_code == 2, result.output
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    lines = [ln for ln in result.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith(f"error: {field}:"), result.stderr
    assert "Traceback" not in result.output
    return lines[0]


@pytest.fixture(scope="module")
def lot(tmp_path_factory) -> dict:
    return perpendicular_lot().to_dict()


def _write(tmp_path: Path, data, name: str = "lot.json", bom: bool = False) -> Path:
    path = tmp_path / name
    text = data if isinstance(data, str) else json.dumps(data)
    path.write_text(text, encoding="utf-8-sig" if bom else "utf-8")
    return path


def test_deep_nesting_is_one_line_not_a_recursion_error(tmp_path, lot) -> None:
    text = json.dumps(lot)[:-1] + ', "extra": ' + "[" * 100_000 + "]" * 100_000 + "}"
    path = _write(tmp_path, text)
    line = _one_line_error(_run("plan", str(path)), str(path))
    assert "nested too deeply" in line
    with pytest.raises(ScenarioError, match="nested too deeply"):
        load_scenario(path)


@pytest.mark.parametrize("value", [1e200, -1e308, 1e15])
def test_far_vertices_are_refused_before_any_geometry(tmp_path, lot, value: float) -> None:
    """1e200-1e308 segfaulted in the clearance field or raised in GEOS; at 1e15 the verifier's
    rounding allowance (4 m) hid wrong steps."""
    data = json.loads(json.dumps(lot))
    data["obstacles"][2]["polygon"][1] = [value, 0.0]
    line = _one_line_error(_run("plan", str(_write(tmp_path, data))), "obstacles[2].polygon[1][0]")
    assert "farther out than parkplan accepts" in line


def test_a_triangle_at_plus_minus_1e308_is_refused(tmp_path, lot) -> None:
    data = json.loads(json.dumps(lot))
    data["obstacles"].append({"polygon": [[-1e308, -1e308], [1e308, -1e308], [0.0, 1e308]]})
    _one_line_error(_run("plan", str(_write(tmp_path, data))), "obstacles[10].polygon[0][0]")


def test_the_base_lot_moved_by_1e15_is_refused_not_verified(tmp_path, lot) -> None:
    data = json.loads(json.dumps(lot))
    data.pop("slot_polygon", None)
    for pose in (data["start"], data["goal"]):
        pose["x"] += 1e15
    data["obstacles"] = [{"polygon": [[x + 1e15, y] for x, y in ob["polygon"]]} for ob in data["obstacles"]]
    data["bounds"]["xmin"] += 1e15
    data["bounds"]["xmax"] += 1e15
    _one_line_error(_run("plan", str(_write(tmp_path, data))), "obstacles[0].polygon[0][0]")
    data["obstacles"] = []
    _one_line_error(_run("plan", str(_write(tmp_path, data))), "goal.x")


def test_the_verifier_refuses_coordinates_it_cannot_resolve() -> None:
    """An independent guard: poses far out are not passed on the strength of a 4 m allowance."""
    from parkplan.verify import verify_path

    far = 1e15
    poses = np.column_stack((far + np.linspace(0.0, 1.0, 11), np.zeros(11), np.zeros(11)))
    scenario = Scenario(start=[0.0, 0.0, 0.0], goal=[1.0, 0.0, 0.0], obstacles=())
    check = verify_path(scenario, poses)
    assert not check.ok and any("resolve" in v for v in check.violations), check.violations


@pytest.mark.parametrize("field,value", [("xmax", 1e11), ("ymin", -1e14)])
def test_huge_bounds_name_the_bounds_not_an_internal_wall(tmp_path, lot, field: str, value: float) -> None:
    data = json.loads(json.dumps(lot))
    data["bounds"][field] = value
    line = _one_line_error(_run("plan", str(_write(tmp_path, data))), f"bounds.{field}")
    assert "obstacles[" not in line


def test_scale_limits_hold_for_the_python_api() -> None:
    base = perpendicular_lot()
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    far = square + [MAX_EXTENT + 10.0, 0.0]
    with pytest.raises(ScenarioError, match=r"^obstacles\[10\]\.polygon\[0\]: lies"):
        Scenario(start=base.start, goal=base.goal, obstacles=(*base.obstacles, far))
    with pytest.raises(ScenarioError, match=r"^start\[0\]: "):
        Scenario(start=[2 * MAX_COORDINATE, 0.0, 0.0], goal=base.goal, obstacles=())
    many = tuple(square + [0.0, 2.0 * i] for i in range(MAX_OBSTACLES + 1))
    with pytest.raises(ScenarioError, match=r"^obstacles: 10001 obstacles"):
        Scenario(start=base.start, goal=base.goal, obstacles=many)
    ring = np.column_stack((np.cos(np.linspace(0, 2 * np.pi, MAX_VERTICES + 2)[:-1]),
                            np.sin(np.linspace(0, 2 * np.pi, MAX_VERTICES + 2)[:-1])))  # fmt: skip
    with pytest.raises(ScenarioError, match=r"^obstacles\[0\]\.polygon: brings the vertices"):
        Scenario(start=[-8.0, 0.0, 0.0], goal=[8.0, 0.0, 0.0], obstacles=(ring * 3.0,))


def test_a_scenario_at_the_limits_is_accepted() -> None:
    """The limits refuse what is beyond them only: geometry just inside stays valid."""
    base = perpendicular_lot()
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    near = square + [MAX_EXTENT - 2.0, 0.0]
    sc = Scenario(start=base.start, goal=base.goal, obstacles=(*base.obstacles, near))
    assert len(sc.obstacles) == len(base.obstacles) + 1
    moved = Scenario(start=[1e10, 0.0, 0.0], goal=[1e10 + 5.0, 0.0, 0.0], obstacles=())
    assert moved.start[0] == 1e10


@pytest.mark.parametrize("margin", ["1e20", "inf", "11"])
def test_huge_safety_margin_is_refused_up_front(margin: str) -> None:
    """1e20 ran the target tree's line builder for minutes; inf planned a path the verifier failed."""
    line = _one_line_error(_run("plan", "perpendicular", "--safety-margin", margin), "--safety-margin")
    assert "[0, 10]" in line


def test_a_small_steering_limit_names_no_internal_setting() -> None:
    """--max-steer-deg 0.5 was refused with an error about steer_resolution, which no option sets."""
    result = _run("plan", "perpendicular", "--max-steer-deg", "0.5", "--time-limit", "0.5", "--max-steps",
                  "2000", "--no-trajectory")  # fmt: skip
    assert "steer_resolution" not in result.output
    assert result.exit_code in (0, 1), result.output  # planned (or failed to): not refused
    assert "status" in result.stdout


def test_steering_grid_below_its_resolution() -> None:
    from parkplan.geometry.pursuit import steering_grid

    car = Vehicle(max_steer_deg=0.5)
    kappa = steering_grid(car, math.radians(1.0))
    assert len(kappa) == 3 and kappa[1] == 0.0
    assert np.isclose(np.arctan(kappa[-1] * car.wheelbase), car.max_steer)


def test_out_to_a_full_device_is_one_line(tmp_path) -> None:
    if not Path("/dev/full").exists():
        pytest.skip("no /dev/full here")
    line = _one_line_error(_run("plan", "perpendicular", "--stop", "early", "--out", "/dev/full"), "--out")
    assert "cannot write /dev/full" in line


@pytest.mark.parametrize("option", ["--out", "--plot", "--tpcap-csv", "--profile", "--animate"])
def test_empty_output_names_are_refused(option: str) -> None:
    line = _one_line_error(_run("plan", "perpendicular", option, ""), option)
    assert "empty file name" in line


def test_a_plot_named_only_by_its_extension_is_refused(tmp_path) -> None:
    line = _one_line_error(_run("plan", "perpendicular", "--plot", str(tmp_path / ".png")), "--plot")
    assert "no file name before the extension" in line
    assert not list(tmp_path.iterdir())


def test_scenario_out_empty_and_full(tmp_path) -> None:
    _one_line_error(_run("scenario", "perpendicular", "--out", ""), "--out")
    if Path("/dev/full").exists():
        _one_line_error(_run("scenario", "perpendicular", "--out", "/dev/full"), "--out")


def _case_text(*numbers: str) -> str:
    head = ["0", "0", "0", "5", "0", "0", "1", "3"]
    return ",".join(head + ["10", "10", "11", "10", "10", "11", *numbers]) + "\n"


@pytest.mark.parametrize("item", ["1_000", "\u0661\u0662", "\uff11", "0x10", " 1e3x"])
def test_tpcap_numbers_are_ascii_decimals(tmp_path, item: str) -> None:
    text = _case_text().replace(",11,10,", f",{item},10,", 1)
    path = tmp_path / "Case1.csv"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(TpcapError, match="item 10 is not a number"):
        read_tpcap_case(path)
    _one_line_error(_run("plan", str(path)), "Case1.csv")


def test_tpcap_ordinary_numbers_still_read(tmp_path) -> None:
    path = tmp_path / "Case1.csv"
    path.write_text(_case_text().replace(",11,10,", ",+11.,10,", 1).replace(",10,11\n", ",1.0e1,.11E2\n"))
    case = read_tpcap_case(path)
    assert case.obstacles[0].tolist() == [[10.0, 10.0], [11.0, 10.0], [10.0, 11.0]]


def test_a_json_file_with_a_byte_order_mark_reads_like_a_csv_with_one(tmp_path, lot) -> None:
    path = _write(tmp_path, lot, bom=True)
    assert load_scenario(path).name == "perpendicular"
    result = _run("plan", str(path), "--stop", "early", "--no-trajectory")
    assert result.exit_code == 0, result.output


def test_serve_api_refuses_the_same_inputs_in_one_line(lot) -> None:
    from parkplan.web.api import handle

    far = json.loads(json.dumps(lot))
    far["obstacles"][0]["polygon"][0] = [1e300, 0.0]
    status, answer = handle(json.dumps({"scenario": far}).encode())
    assert status == 400 and answer["error"].startswith("scenario.obstacles[0].polygon[0][0]:"), answer
    deep = b'{"scenario": ' + b"[" * 100_000 + b"]" * 100_000 + b"}"
    status, answer = handle(deep)
    assert status == 400 and "nested too deeply" in answer["error"]


def test_scenario_from_dict_refuses_too_many_obstacles_before_checking_them() -> None:
    data = perpendicular_lot().to_dict()
    data["obstacles"] = [{"polygon": "not checked"}] * (MAX_OBSTACLES + 1)
    with pytest.raises(ScenarioError, match=r"^obstacles: 10001 obstacles"):
        scenario_from_dict(data)


def test_a_vehicle_step_of_a_tenth_of_a_millimetre_is_refused(tmp_path, lot) -> None:
    """0.1 mm motions made one target-tree kernel call run 40 s past a 2 s limit."""
    data = json.loads(json.dumps(lot))
    data["vehicle"]["step"] = 1e-4
    line = _one_line_error(_run("plan", str(_write(tmp_path, data)), "--time-limit", "2"), "vehicle.step")
    assert "[0.01, 5]" in line


@pytest.mark.parametrize("field,value", [("wheelbase", 1e-300), ("wheelbase", 5e-324), ("width", 1e9),
                                         ("max_speed", 1e-300)])  # fmt: skip
def test_degenerate_cars_are_refused(tmp_path, lot, field: str, value: float) -> None:
    """A wheelbase of 1e-300 m divided by zero in the planner and gave a "success" the verifier
    refused (found by benchmarks/fuzz.py)."""
    data = json.loads(json.dumps(lot))
    data["vehicle"][field] = value
    _one_line_error(_run("plan", str(_write(tmp_path, data))), f"vehicle.{field}")


def test_a_car_option_out_of_range_names_the_option() -> None:
    line = _one_line_error(_run("plan", "perpendicular", "--max-speed", "1000"), "--max-speed")
    assert "[0.01, 100]" in line


def test_plan_file_with_an_integer_beyond_any_float_is_one_line() -> None:
    from parkplan.world.planfile import PlanFileError, plan_from_dict

    doc = {"poses": [[0.0, 0.0, 10**400]], "directions": [], "steering": [], "source": [],
           "scenario": perpendicular_lot().to_dict()}  # fmt: skip
    with pytest.raises(PlanFileError, match="^poses: must be a list of numbers"):
        plan_from_dict(doc)


def test_a_tpcap_vertex_at_1e200_is_one_line(tmp_path) -> None:
    path = tmp_path / "Case3.csv"
    path.write_text(_case_text().replace(",10,10,11,10,", ",1e200,10,11,10,", 1))
    line = _one_line_error(_run("plan", str(path)), "Case3")
    assert "obstacles[0].polygon[0][0]" in line and "farther out" in line


def test_a_steering_limit_of_1e_300_degrees_is_refused(tmp_path, lot) -> None:
    """It overflowed an integer conversion in the planner (found by benchmarks/fuzz.py)."""
    data = json.loads(json.dumps(lot))
    data["vehicle"]["max_steer_deg"] = 1e-300
    _one_line_error(_run("plan", str(_write(tmp_path, data))), "vehicle.max_steer_deg")
    _one_line_error(_run("plan", "perpendicular", "--max-steer-deg", "0.01"), "--max-steer-deg")


@pytest.mark.parametrize("trees", [{"search": {"nodes": [[0.0, 0.0, 0.0]], "parents": True}},
                                   {"target": 5}, {"target": [[1.0, 2.0, 3.0]]}])  # fmt: skip
def test_plan_file_trees_of_the_wrong_shape_are_one_line(trees) -> None:
    from parkplan.world.planfile import PlanFileError, plan_from_dict

    doc = {"poses": [[-8.0, 3.25, 0.0]], "directions": [], "steering": [], "source": [], "trees": trees,
           "scenario": perpendicular_lot().to_dict()}  # fmt: skip
    with pytest.raises(PlanFileError, match=r"^trees\."):
        plan_from_dict(doc)


def test_plan_file_sources_that_are_not_names_are_one_line() -> None:
    from parkplan.world.planfile import PlanFileError, plan_from_dict

    doc = {"poses": [[-8.0, 3.25, 0.0], [-7.9, 3.25, 0.0]], "directions": [1], "steering": [0.0],
           "source": [[]], "scenario": perpendicular_lot().to_dict()}  # fmt: skip
    with pytest.raises(PlanFileError, match=r"^source: unknown step source \[\]"):
        plan_from_dict(doc)
