"""parkplan: collision-free parking manoeuvres, model-based RRT with imagination (Feng et al.).

The public API: plan a scenario, look at the result, verify it.

>>> import parkplan
>>> scenario = parkplan.perpendicular_lot()
>>> result = parkplan.plan(scenario, parkplan.PlannerSettings(stop="early"), seed=7)
>>> result.status
<Status.SUCCESS: 'success'>
>>> result.path.poses.shape[1], result.path.cusps <= 3
(3, True)
>>> parkplan.verify_result(scenario, result).ok
True
>>> trajectory = result.trajectory  # timed, within the car's speed, acceleration, steering rate
>>> bool(trajectory.duration > 0), bool(abs(trajectory.v).max() <= scenario.vehicle.max_speed)
(True, True)
>>> parkplan.verify_trajectory(scenario, trajectory).ok
True

The layers, each a subpackage: :mod:`parkplan.geometry` (poses, the car, collision, point
pursuit), :mod:`parkplan.world` (scenarios, lots, TPCAP cases, results), :mod:`parkplan.planning`
(the model-based planner: target trees, RRT, smoothing, Reeds-Shepp shortcuts, the path cost),
:mod:`parkplan.trajectory` (time,
speed and steering rate along any planner's path), :mod:`parkplan.baselines` (Hybrid A*, OMPL),
:mod:`parkplan.evaluation` (benchmark, figures), :mod:`parkplan.viz` (plots);
:mod:`parkplan.verify` checks any path and trajectory without trusting a planner.
"""

from importlib.metadata import PackageNotFoundError, version

from parkplan import _cache  # noqa: F401  first: before numba, a read-only install caches per user
from parkplan.baselines.hybrid_astar import HybridAStarSettings, plan_hybrid_astar
from parkplan.geometry.vehicle import TPCAP_VEHICLE, Vehicle
from parkplan.planning.cost import CostSettings, path_cost
from parkplan.planning.cusp_repair import RepairSettings
from parkplan.planning.planner import ParkingPlanner, PlannerSettings, PlannerStats, plan, warm_up
from parkplan.planning.region import RegionSettings
from parkplan.planning.shortcut import ShortcutSettings
from parkplan.planning.slot_exit import ExitSettings
from parkplan.planning.smoothing import SmoothingSettings
from parkplan.planning.target_tree import TargetTree, TreeSettings
from parkplan.trajectory.stage import TrajectorySettings, make_trajectory, trajectory_of
from parkplan.verify import (
    TrajectoryVerification,
    Verification,
    verify_path,
    verify_result,
    verify_trajectory,
)
from parkplan.world.classify import ClassifySettings, SlotClass, classify
from parkplan.world.generate import LotRanges, random_lot
from parkplan.world.generate import lots as random_lots
from parkplan.world.lots import BUILTIN_LOTS, builtin_scenario, echelon_lot, parallel_lot, perpendicular_lot
from parkplan.world.planfile import PlanFile, PlanFileError, plan_document, read_plan, write_plan
from parkplan.world.result import Path, PlanResult, PlanStats, SearchTree, Status
from parkplan.world.scenario import Scenario, ScenarioError, load_scenario
from parkplan.world.sources import load_source
from parkplan.world.tpcap import tpcap_scenario
from parkplan.world.trajectory import Trajectory

try:
    __version__ = version("parkplan")
except PackageNotFoundError:  # run from a source tree that was never installed
    __version__ = "0+unknown"

__all__ = [
    "BUILTIN_LOTS",
    "TPCAP_VEHICLE",
    "ClassifySettings",
    "CostSettings",
    "ExitSettings",
    "HybridAStarSettings",
    "LotRanges",
    "ParkingPlanner",
    "Path",
    "PlanFile",
    "PlanFileError",
    "PlanResult",
    "PlanStats",
    "PlannerSettings",
    "PlannerStats",
    "RegionSettings",
    "RepairSettings",
    "Scenario",
    "ScenarioError",
    "SearchTree",
    "ShortcutSettings",
    "SlotClass",
    "SmoothingSettings",
    "Status",
    "TargetTree",
    "Trajectory",
    "TrajectorySettings",
    "TrajectoryVerification",
    "TreeSettings",
    "Vehicle",
    "Verification",
    "__version__",
    "builtin_scenario",
    "classify",
    "echelon_lot",
    "load_scenario",
    "load_source",
    "make_trajectory",
    "parallel_lot",
    "path_cost",
    "perpendicular_lot",
    "plan",
    "plan_document",
    "plan_hybrid_astar",
    "random_lot",
    "random_lots",
    "read_plan",
    "tpcap_scenario",
    "trajectory_of",
    "verify_path",
    "verify_result",
    "verify_trajectory",
    "warm_up",
    "write_plan",
]
