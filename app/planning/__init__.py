"""What to do: the planning problem of a robot on the belt, the planners that order its picks (one robot or
a cell), and the schedule a pick order makes."""

from app.planning.base import PlannerError as PlannerError
from app.planning.base import PlanResult as PlanResult
from app.planning.registry import DEFAULT_PLANNER as DEFAULT_PLANNER
from app.planning.registry import GA_PLANNERS as GA_PLANNERS
from app.planning.registry import PLANNER_NAMES as PLANNER_NAMES
from app.planning.registry import ga_defaults as ga_defaults
from app.planning.registry import run_planner as run_planner
