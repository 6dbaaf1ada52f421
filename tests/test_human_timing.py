"""The human-like timing section: its records, report and claim rows (the walks themselves are tested with the
two-domain gait in test_two_domain.py; the section's own figures are generated for the site and by
``reproduce --human-timing``)."""

from __future__ import annotations

import json
import subprocess
from dataclasses import replace

import pytest
from conftest import KNEEWALKER

from kneewalker.study.claims import HUMAN_TIMING_KEYS, human_timing_claims
from kneewalker.study.human_timing import HumanTiming, TimingRow, TrackingRow, report_lines, tracking_table
from kneewalker.study.paper import StudySettings
from kneewalker.walker import InvalidArgumentError


def _section(gps: float = 5.5, failure: str | None = None) -> HumanTiming:
    rows = (TimingRow("one domain (torque cost)", 0.0, 12.0, 9.2, 0.27, 0.23, 1095.0, 1.1),
            TimingRow("one domain, human cost (weight 10)", 0.0, 10.1, 2.9, 0.45, 0.73, 6199.0, 2.8),
            TimingRow("two domains, torque cost", 0.36, 25.7, 30.5, 1.77, 0.58, 9.1e4, 4.8),
            TimingRow("two domains, human cost (weight 10, time-normalised)", 0.36, gps, 11.9, 1.5, 0.66, 1.3e5, 6.9))
    tracking = tuple(TrackingRow(c, s, 4, 4 if failure is None or (c, s) != ("smc", 0.9) else 1,
                                 None if (c, s) != ("smc", 0.9) else failure, 4, 0.01, 600.0, 350.0, 0.002)
                     for c in ("ctm", "smc", "qp") for s in (0.9, 1.0, 1.1))
    return HumanTiming("very_slow", 0.36, 10.0, 1.0, rows, tracking)


def test_the_section_round_trips_through_json():
    section = _section(failure="lift-off")
    assert HumanTiming.from_dict(json.loads(json.dumps(section.to_dict()))) == section
    assert section.human.double_support == 0.36 and section.baseline().gps_time == 10.1


@pytest.mark.parametrize(("gps", "failure", "verdicts"), [(5.5, None, ("agrees", "agrees")),
                                                           (6.5, None, ("differs", "agrees")),
                                                           (5.5, "lift-off", ("agrees", "differs"))])
def test_the_claim_rows_are_judged_by_their_rules(gps, failure, verdicts):
    claims = human_timing_claims(_section(gps, failure))
    assert tuple(c.key for c in claims) == HUMAN_TIMING_KEYS
    assert tuple(c.verdict for c in claims) == verdicts
    if failure:
        assert "SMC at 90% (lift-off)" in claims[1].ours and claims[1].figures == {"walked": 8, "walks": 9}


def test_the_gps_claim_needs_the_step_closer_than_the_one_domain_gait():
    section = _section(5.5)
    worse = replace(section, rows=(*section.rows[:1], replace(section.rows[1], gps_time=5.0), *section.rows[2:]))
    assert human_timing_claims(worse)[0].verdict == "differs"


def test_the_report_names_the_figures_and_every_walk():
    section = _section(failure="lift-off")
    text = "\n".join(report_lines(section))
    assert "## Human-like timing" in text and "5.50 deg time-normalised against 10.10 deg" in text
    assert "8 of 9 walks" in text
    table = tracking_table(section)
    assert table.count("\n| ") == 9 and "1 of 4 (lift-off)" in table


def test_the_section_sets_its_own_floor():
    with pytest.raises(InvalidArgumentError, match="set their own floors"):
        StudySettings(human_timing=True, friction=0.5).validated()
    out = subprocess.run([KNEEWALKER, "reproduce", "--human-timing", "--friction", "0.5"], capture_output=True,
                         text=True)
    assert out.returncode == 2 and "--human-timing" in out.stderr and "Traceback" not in out.stderr
    help_text = subprocess.run([KNEEWALKER, "reproduce", "--help"], capture_output=True, text=True).stdout
    assert "--human-timing" in help_text and "110%" in help_text
