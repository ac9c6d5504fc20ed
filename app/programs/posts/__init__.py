"""Posts: a verified robot program as a controller's own language (ABB RAPID for the SCARA, G-code for the
gantry), from the program's JSON alone; `targets` names them, `common` is the timeline they share."""

from app.programs.posts.common import PostError as PostError
from app.programs.posts.common import Target as Target
from app.programs.posts.gcode import post_gcode as post_gcode
from app.programs.posts.rapid import post_rapid as post_rapid
from app.programs.posts.targets import TARGET_NAMES as TARGET_NAMES
from app.programs.posts.targets import TARGETS as TARGETS
from app.programs.posts.targets import check_target as check_target
from app.programs.posts.targets import post_program as post_program
from app.programs.posts.targets import target_of as target_of
