"""The coordinated planner of a cell of 1-4 robots on one belt (which robot takes which cube, in what order),
and the exact yardstick it is measured against on small instances.
"""

from app.planning.cell.evaluate import Cell as Cell
from app.planning.cell.exact import EXACT_CUBE_LIMIT as EXACT_CUBE_LIMIT
from app.planning.cell.exact import solve_cell_exact as solve_cell_exact
from app.planning.cell.ga import LINE_OPTIONS as LINE_OPTIONS
from app.planning.cell.ga import CellGAOptions as CellGAOptions
from app.planning.cell.ga import plan_cell as plan_cell
from app.planning.cell.ga import repair_cell as repair_cell
from app.planning.cell.plan import MAX_ROBOTS as MAX_ROBOTS
from app.planning.cell.plan import CellPlan as CellPlan
from app.planning.cell.search import climb as climb
from app.planning.cell.seeds import independent_plan as independent_plan
