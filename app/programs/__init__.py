"""What leaves the tool: the robot program's file format (`format`, which the verifier shares) and the compiler
from a schedule to a program (`compile`, not re-exported here: it belongs to the planner's side)."""

from app.programs.format import CELL_FORMAT as CELL_FORMAT
from app.programs.format import PROGRAM_FORMAT as PROGRAM_FORMAT
from app.programs.format import Instruction as Instruction
from app.programs.format import Program as Program
from app.programs.format import ProgramError as ProgramError
from app.programs.format import ProgramEvent as ProgramEvent
from app.programs.format import dumps_program as dumps_program
from app.programs.format import load_program as load_program
from app.programs.format import validate_program as validate_program
from app.programs.format import write_program_json as write_program_json
from app.programs.format import write_trajectory_csv as write_trajectory_csv
