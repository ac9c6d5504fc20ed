"""Rebuild the golden posts, on purpose only: `python -m tests.golden.regenerate_posts` from the repository.

One golden per target, each on its shipped cell: the RAPID module of scenes/scara.json and the G-code of
scenes/gantry.json, posted from the same programs as the golden programs (regenerate.py: the scene in
arrival order by the "sequential" planner record, plan_time_s 0). tests/test_post.py compares the posts
of fresh programs with these files byte for byte.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from app.io.files import write_atomic
from app.paths import SCENES_DIR
from app.programs.posts import post_program
from tests.golden.regenerate import paper_program_dict

HERE = Path(__file__).parent
# target -> (the shipped scene it is posted on, the golden file)
GOLDEN_POSTS = {
    "rapid": (SCENES_DIR / "scara.json", HERE / "scara_sequential.mod"),
    "gcode": (SCENES_DIR / "gantry.json", HERE / "gantry_sequential.ngc"),
}


def golden_program(target: str) -> dict[str, Any]:
    """The program a target's golden post is made of."""
    return paper_program_dict(scene_path=GOLDEN_POSTS[target][0])


def main() -> None:
    """Write every golden post of GOLDEN_POSTS."""
    for target, (_, golden) in GOLDEN_POSTS.items():
        text = post_program(golden_program(target), target)
        write_atomic(golden, lambda f, text=text: f.write(text))
        print(f"wrote {golden}")


if __name__ == "__main__":
    main()
