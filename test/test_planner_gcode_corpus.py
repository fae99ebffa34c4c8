"""Real programs nobody here wrote (test/data/gcode: LinuxCNC's trajectory-planner test programs, GPL-2.0-or-later,
see the README there) through the planner on robot6: each plans or gets a clean message naming a line or a path
sample; nothing crashes. The quick tests plan whole; the performance programs (up to 39 minutes of machining,
`scripts/gcode_corpus.py` plans them whole) go whole through the interpreter here."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest

from millbot_planner.gcode import GCodeError, read_gcode

sys.path.insert(0, str(Path(__file__).parents[1] / "scripts"))
from gcode_corpus import CORPUS, AirCuts, Outcome, plan_program, programs  # noqa: E402  (the script's own runner)

QUICK = CORPUS / "linuxcnc" / "quick-tests"
PERFORMANCE = CORPUS / "linuxcnc" / "performance"
NAMED = re.compile(r"\.ngc:\d+: |path sample \d+ ")  # a refusal names the program line or the path sample


@pytest.fixture(scope="module")
def air_cuts():
    with AirCuts.installed() as handler:
        yield handler


def _report(outcomes: list[Outcome], capsys, title: str) -> None:
    with capsys.disabled():
        print(f"\n{title}")
        for outcome in outcomes:
            print(f"  {outcome.result:8s} {outcome.program.name:40s} {outcome.detail[:100]}")


def test_the_quick_test_programs_plan_whole_on_robot6(air_cuts, capsys):
    """Waypoints at 250 Hz: the same programs through the same code, a quarter of the IK (49 → 28 s here; at
    1 kHz the 56 programs plan too, 2026-12-21)."""
    outcomes = [
        plan_program(program, "robot6", 0.0, "auto", air_cuts, plan_rate=250.0) for program in programs([str(QUICK)])
    ]
    _report(outcomes, capsys, "LinuxCNC quick-tests on robot6 (whole programs)")
    assert len(outcomes) == 56
    assert not [o for o in outcomes if o.result == "crashed"]
    assert all(NAMED.search(o.detail) for o in outcomes if o.result == "refused")
    assert sum(o.result == "planned" for o in outcomes) >= 0.9 * len(outcomes)


def test_the_performance_programs_go_whole_through_the_interpreter(capsys):
    """Front end only here (the programs are up to 39 minutes of machining; the script plans them whole)."""
    outcomes = []
    with AirCuts.installed():
        for program in programs([str(PERFORMANCE)]):
            try:
                path = read_gcode(program)
                outcomes.append(
                    Outcome(program, "planned", f"{path.n_points} points, {path.segment_lengths.sum():.2f} m", 0.0)
                )
            except GCodeError as exc:
                outcomes.append(Outcome(program, "refused", str(exc), 0.0))
    _report(outcomes, capsys, "LinuxCNC performance programs through the interpreter")
    assert len(outcomes) == 26 and all(o.result == "planned" for o in outcomes)


def test_a_fanuc_post_style_program_plans_with_the_fanuc_dialect_only(air_cuts):
    """Facing, a G41 contour and a G98 G81 drilling cycle as a Fanuc-family post writes them, then bare Z25. after
    G80 and the G53/G28 retracts."""
    program = CORPUS / "millbot" / "fanuc_post_style.nc"
    refused = plan_program(program, "robot6", 0.0, "auto", air_cuts)
    assert refused.result == "refused" and "fanuc_post_style.nc:61: Cannot use axis values" in refused.detail
    assert "--dialect fanuc" in refused.detail
    planned = plan_program(program, "robot6", 0.0, "auto", air_cuts, dialect="fanuc")
    assert planned.result == "planned" and not air_cuts.lines, planned.detail
