"""The running line: a feed seen by a camera, one to four robots, policies, interlocks and the line report.

It builds on planning (one decision problem per robot) and the program compiler.
"""

# Light on purpose: importing these loads numpy and the planners, not placo, yourdfpy, coal or matplotlib
# (the cell folder, whose check loads coal, stays app.line.cell_folder). The function `hindsight` is not
# bound here: it would hide the module app.line.hindsight of the same name.
from app.line.curves import KpiCurves as KpiCurves
from app.line.curves import kpi_curves as kpi_curves
from app.line.curves import series_csv as series_csv
from app.line.engine import LINE_TRAJECTORY_DT as LINE_TRAJECTORY_DT
from app.line.engine import CubeOutcome as CubeOutcome
from app.line.engine import LineProgress as LineProgress
from app.line.engine import LineRun as LineRun
from app.line.engine import RobotRun as RobotRun
from app.line.engine import cell_manifest as cell_manifest
from app.line.engine import check_layout as check_layout
from app.line.engine import line_program as line_program
from app.line.engine import line_programs as line_programs
from app.line.engine import line_simulation as line_simulation
from app.line.engine import probe_cubes as probe_cubes
from app.line.engine import run_line as run_line
from app.line.hindsight import Hindsight as Hindsight
from app.line.hindsight import hindsight_limit as hindsight_limit
from app.line.hindsight import hindsight_value as hindsight_value
from app.line.interlock import Hold as Hold
from app.line.interlock import Zone as Zone
from app.line.layout import line_layout as line_layout
from app.line.policy import DEFAULT_POLICY as DEFAULT_POLICY
from app.line.policy import POLICIES as POLICIES
from app.line.policy import Decision as Decision
from app.line.policy import Policy as Policy
from app.line.policy import Turn as Turn
from app.line.policy import make_policy as make_policy
from app.line.report import REPORT_FORMAT as REPORT_FORMAT
from app.line.report import line_report as line_report
from app.line.report import plot_line as plot_line
from app.line.report import report_schema_error as report_schema_error
from app.line.report import summary_table as summary_table
