"""Every subcommand, bad values: exit code 2, exactly one line on stderr, no traceback, no output file changed.

Each case runs the installed ``kneewalker`` script in a folder holding a sentinel output file that the
command names as its output; the sentinel must be byte for byte the same afterwards.
"""

from __future__ import annotations

import json
import subprocess
from concurrent.futures import ThreadPoolExecutor

import pytest
from conftest import KNEEWALKER, write_mutated_urdf

SENTINEL = "sentinel: this file must not change\n"


@pytest.fixture(scope="module")
def files(tmp_path_factory, default_gait, biped):
    """Good and bad input files, shared by the cases."""
    from kneewalker.study import StudyContext, run_scenario

    d = tmp_path_factory.mktemp("inputs")
    default_gait.save(d / "gait.json")
    good = default_gait.to_dict()

    def gait_with(**changes):
        data = json.loads(json.dumps(good))
        for key, value in changes.items():
            if key == "grid_t":
                data["grid"]["t"] = data["grid"]["t"][:-1]
            else:
                data[key] = value
        return json.dumps(data)

    (d / "step_time_zero.json").write_text(gait_with(step_time=0))
    (d / "step_time_huge.json").write_text(gait_with(step_time=1e300))
    (d / "step_length_nan.json").write_text(gait_with(step_length=float("nan")))
    (d / "step_length_negative.json").write_text(gait_with(step_length=-0.5))
    (d / "segments_negative.json").write_text(gait_with(segments=-3))
    (d / "grid_short.json").write_text(gait_with(grid_t=True))
    huge = json.loads(json.dumps(good))
    huge["polynomial"]["coefficients"][0][3] = 1e150
    (d / "huge_coefficients.json").write_text(json.dumps(huge))
    huge = json.loads(json.dumps(good))
    huge["grid"]["T"][5][1] = 1e300
    (d / "huge_torque.json").write_text(json.dumps(huge))
    urdf = biped.urdf_path.read_text()
    (d / "entity.urdf").write_text(urdf.replace("<robot", '<!DOCTYPE robot [<!ENTITY m "7.5">]>\n<robot', 1))
    (d / "deep.json").write_text("[" * 100_000 + "]" * 100_000)
    (d / "binary.json").write_bytes(bytes(range(256)) * 8)
    result = run_scenario(StudyContext(biped, default_gait), "ctm", steps=1).to_dict()

    def result_with(mutate):
        data = json.loads(json.dumps(result))
        mutate(data)
        return json.dumps(data)

    (d / "result.json").write_text(json.dumps(result))
    (d / "impacts_int.json").write_text(result_with(lambda r: r.update(impacts=[1])))
    (d / "q_nan.json").write_text(result_with(lambda r: r["arrays"]["q"][0].__setitem__(0, float("nan"))))
    (d / "t_nan.json").write_text(result_with(lambda r: r["arrays"]["t"].__setitem__(0, float("nan"))))
    (d / "step_short.json").write_text(result_with(lambda r: r["arrays"].update(step=r["arrays"]["step"][:-5])))
    (d / "x_inf.json").write_text(result_with(lambda r: r["arrays"]["x_offset"].__setitem__(3, float("inf"))))
    (d / "x_short.json").write_text(result_with(lambda r: r["arrays"].update(x_offset=[0.0])))

    def mesh(filename):
        def mutate(root):
            geometry = root.find("link[@name='thigh_a']/visual/geometry")
            for child in list(geometry):
                geometry.remove(child)
            geometry.append(__import__("xml.etree.ElementTree").etree.ElementTree.Element("mesh",
                                                                                           filename=filename))
        return mutate

    for name, filename in (("mesh_passwd", "/etc/passwd"), ("mesh_http", "http://example.org/a.stl"),
                           ("mesh_package", "package://nowhere/a.stl")):
        write_mutated_urdf(d, name, mesh(filename))
    write_mutated_urdf(d, "nan_origin", lambda root: root.find("link[@name='shank_a']/collision/origin")
                       .set("xyz", "0 0 nan"))
    (d / "cells").mkdir()
    (d / "cells" / "cells.jsonl").write_bytes(b"\x00\xff\xfe garbage \x80\x81\n" * 10)
    return d


G = "{d}/gait.json"
# (name, argv); "{out}" is the sentinel output file or folder, "{d}" the inputs folder.
CASES = [
    ("simulate steps huge", ["simulate", "--controller", "ctm", "--gait", G, "--steps", "1000000000", "-o", "{out}"]),
    ("simulate steps overflow", ["simulate", "--controller", "ctm", "--gait", G, "--steps", "99999999999999999999"]),
    ("simulate steps zero", ["simulate", "--controller", "ctm", "--gait", G, "--steps", "0", "-o", "{out}"]),
    ("simulate omega huge", ["simulate", "--controller", "ctm", "--gait", G, "--omega-n", "1e308", "-o", "{out}"]),
    ("simulate omega nan", ["simulate", "--controller", "smc", "--gait", G, "--omega-n", "nan", "-o", "{out}"]),
    ("simulate mass negative", ["simulate", "--controller", "ctm", "--gait", G, "--mass-scale", "-1"]),
    ("simulate ankle negative", ["simulate", "--controller", "ctm", "--gait", G, "--ankle-limit", "-1", "-o",
                                 "{out}"]),
    ("simulate ankle nan", ["simulate", "--controller", "ctm", "--gait", G, "--ankle-limit", "nan"]),
    ("simulate limits short", ["simulate", "--controller", "ctm", "--gait", G, "--torque-limits", "1,2"]),
    ("simulate controller", ["simulate", "--controller", "pid", "--gait", G]),
    ("simulate friction negative", ["simulate", "--controller", "ctm", "--gait", G, "--friction", "-0.1", "-o",
                                    "{out}"]),
    ("simulate friction inf", ["simulate", "--controller", "ctm", "--gait", G, "--friction", "inf"]),
    ("simulate kinetic alone", ["simulate", "--controller", "ctm", "--gait", G, "--kinetic-friction", "0.3", "-o",
                                "{out}"]),
    ("simulate kinetic above", ["simulate", "--controller", "ctm", "--gait", G, "--friction", "0.3",
                                "--kinetic-friction", "0.5", "-o", "{out}"]),
    ("view friction no controller", ["view", "--gait", G, "--friction", "0.3", "--html", "{out}"]),
    ("reproduce friction ensemble", ["reproduce", "--friction", "0.3", "--ensemble", "-o", "{outdir}"]),
    ("gait friction negative", ["gait", "--friction", "-1", "-o", "{out}"]),
    ("gait human weight huge", ["gait", "--cost", "human", "--human-weight", "1e9", "-o", "{out}"]),
    ("gait human weights huge", ["gait", "--human-weights", "0,1e9", "-o", "{out}"]),
    ("gait free duration alone", ["gait", "--free-duration", "-o", "{out}"]),
    ("gait moment weight alone", ["gait", "--cost", "human", "--moment-weight", "3", "-o", "{out}"]),
    ("gait moment weight negative", ["gait", "--double-support", "0.3", "--cost", "human", "--moment-weight", "-1",
                                     "-o", "{out}"]),
    ("gait moment weight torque cost", ["gait", "--double-support", "0.3", "--moment-weight", "3", "-o", "{out}"]),
    ("audit missing", ["audit", "{d}/nope.json"]),
    ("audit not a kneewalker file", ["audit", "{d}/entity.urdf"]),
    ("docs no sources", ["docs", "--source", "{d}/no-such-folder", "-o", "{outdir}"]),
    ("simulate gait missing", ["simulate", "--controller", "ctm", "--gait", "{d}/nope.json", "-o", "{out}"]),
    ("simulate gait device", ["simulate", "--controller", "ctm", "--gait", "/dev/zero", "-o", "{out}"]),
    ("simulate gait deep", ["simulate", "--controller", "ctm", "--gait", "{d}/deep.json", "-o", "{out}"]),
    ("simulate gait binary", ["simulate", "--controller", "ctm", "--gait", "{d}/binary.json", "-o", "{out}"]),
    ("simulate step time zero", ["simulate", "--controller", "ctm", "--gait", "{d}/step_time_zero.json"]),
    ("simulate step time huge", ["simulate", "--controller", "ctm", "--gait", "{d}/step_time_huge.json"]),
    ("simulate step length nan", ["simulate", "--controller", "ctm", "--gait", "{d}/step_length_nan.json"]),
    ("simulate step length negative", ["simulate", "--controller", "ctm", "--gait", "{d}/step_length_negative.json"]),
    ("simulate segments negative", ["simulate", "--controller", "ctm", "--gait", "{d}/segments_negative.json"]),
    ("simulate grid short", ["simulate", "--controller", "ctm", "--gait", "{d}/grid_short.json", "-o", "{out}"]),
    ("simulate urdf nan", ["simulate", "--controller", "ctm", "--gait", G, "--urdf", "{d}/nan_origin.urdf"]),
    ("simulate output is a folder", ["simulate", "--controller", "ctm", "--gait", G, "--steps", "1", "-o", "{d}"]),
    ("gait segments huge", ["gait", "--segments", "3000", "-o", "{out}"]),
    ("gait multiplier without hzd", ["gait", "--hzd-max-multiplier", "0.7", "-o", "{out}"]),
    ("gait multiplier above one", ["gait", "--hzd", "--hzd-max-multiplier", "1.5", "-o", "{out}"]),
    ("gait segments few", ["gait", "--segments", "2", "-o", "{out}"]),
    ("gait step time zero", ["gait", "--step-time", "0", "-o", "{out}"]),
    ("gait step length negative", ["gait", "--step-length", "-1", "-o", "{out}"]),
    ("gait step length nan", ["gait", "--step-length", "nan", "-o", "{out}"]),
    ("gait step lengths beyond reach", ["gait", "--step-lengths", "0.6:0.9:0.1", "-o", "{out}"]),
    ("gait step lengths and speeds", ["gait", "--step-lengths", "0.6", "--speeds", "0.7", "-o", "{out}"]),
    ("gait speeds garbage", ["gait", "--speeds", "0.5:x:0.1", "-o", "{out}"]),
    ("gait speeds step time huge", ["gait", "--speeds", "1e-5", "-o", "{out}"]),
    ("gait warm start missing", ["gait", "--warm-start", "{d}/nope.json", "-o", "{out}"]),
    ("gait cost", ["gait", "--cost", "fun", "-o", "{out}"]),
    ("view steps zero", ["view", "--gait", G, "--steps", "0", "--html", "{out}"]),
    ("view steps huge", ["view", "--gait", G, "--steps", "1000000000", "--html", "{out}"]),
    ("view port zero", ["view", "--gait", G, "--port", "0", "--no-browser"]),
    ("view port high", ["view", "--gait", G, "--port", "65536", "--no-browser"]),
    ("view port 70000", ["view", "--gait", G, "--port", "70000", "--no-browser"]),
    ("view result impacts", ["view", "--result", "{d}/impacts_int.json", "--html", "{out}"]),
    ("view result q nan", ["view", "--result", "{d}/q_nan.json", "--html", "{out}"]),
    ("view result t nan", ["view", "--result", "{d}/t_nan.json", "--html", "{out}"]),
    ("view result step short", ["view", "--result", "{d}/step_short.json", "--html", "{out}"]),
    ("view result x inf", ["view", "--result", "{d}/x_inf.json", "--html", "{out}"]),
    ("view result x short", ["view", "--result", "{d}/x_short.json", "--html", "{out}"]),
    ("view result binary", ["view", "--result", "{d}/binary.json", "--html", "{out}"]),
    ("view mesh passwd", ["view", "--result", "{d}/result.json", "--urdf", "{d}/mesh_passwd.urdf", "--html",
                          "{out}"]),
    ("view mesh http", ["info", "--urdf", "{d}/mesh_http.urdf"]),
    ("view mesh package", ["view", "--result", "{d}/result.json", "--urdf", "{d}/mesh_package.urdf", "--html",
                           "{out}"]),
    ("sweep controllers empty", ["sweep", "--gait", G, "--controllers", "", "-o", "{outdir}"]),
    ("sweep controllers unknown", ["sweep", "--gait", G, "--controllers", "ctm,pid", "-o", "{outdir}"]),
    ("sweep limits inf", ["sweep", "--gait", G, "--ankle-limits", "5:inf:1", "-o", "{outdir}"]),
    ("sweep limits huge", ["sweep", "--gait", G, "--ankle-limits", "0:1e9:1e-9", "-o", "{outdir}"]),
    ("sweep limits words", ["sweep", "--gait", G, "--ankle-limits", "a:b", "-o", "{outdir}"]),
    ("sweep masses zero", ["sweep", "--gait", G, "--ankle-limits", "10", "--mass-scales", "0", "-o", "{outdir}"]),
    ("sweep hzd without constraints", ["sweep", "--gait", G, "--controllers", "hzd", "--ankle-limits", "1", "-o",
                                       "{outdir}"]),
    ("sweep workers zero", ["sweep", "--gait", G, "--ankle-limits", "10", "--workers", "0", "-o", "{outdir}"]),
    ("sweep workers negative", ["sweep", "--gait", G, "--ankle-limits", "10", "--workers", "-1", "-o", "{outdir}"]),
    ("sweep scheduler garbage", ["sweep", "--gait", G, "--ankle-limits", "10", "--mass-scales", "1",
                                 "--controllers", "ctm", "--steps", "1", "--scheduler", "garbage", "-o", "{outdir}"]),
    ("sweep cells corrupt", ["sweep", "--gait", G, "--ankle-limits", "10", "--mass-scales", "1", "--controllers",
                             "ctm", "--steps", "1", "-o", "{d}/cells"]),
    ("reproduce workers zero", ["reproduce", "--workers", "0", "-o", "{outdir}"]),
    ("reproduce steps zero", ["reproduce", "--steps", "0", "-o", "{outdir}"]),
    ("gait step time tiny", ["gait", "--step-time", "1e-9", "-o", "{out}"]),
    ("simulate gait huge coefficients", ["simulate", "--controller", "ctm", "--gait", "{d}/huge_coefficients.json"]),
    ("simulate gait huge torque", ["simulate", "--controller", "ctm", "--gait", "{d}/huge_torque.json"]),
    ("simulate plot unknown format", ["simulate", "--controller", "ctm", "--gait", G, "--steps", "1", "--plot",
                                      "{d}/p.xyz"]),
    ("sweep ankle empty element", ["sweep", "--gait", G, "--ankle-limits", "1,,2", "-o", "{outdir}"]),
    ("info urdf entity", ["info", "--urdf", "{d}/entity.urdf"]),
    ("reproduce scheduler without ensemble", ["reproduce", "--scheduler", "tcp://127.0.0.1:9", "-o", "{outdir}"]),
    ("reproduce ensemble scheduler garbage", ["reproduce", "--ensemble", "--scheduler", "garbage", "-o", "{outdir}"]),
    ("info urdf missing", ["info", "--urdf", "{d}/nope.urdf"]),
    ("info urdf nan", ["info", "--urdf", "{d}/nan_origin.urdf"]),
    ("unknown command", ["dance"]),
]


def _run(argv, files, folder):
    """One case in its own folder: (process, sentinel file, sentinel folder)."""
    folder.mkdir()
    out = folder / "out.json"
    out.write_text(SENTINEL)
    outdir = folder / "outdir"
    outdir.mkdir()
    (outdir / "report.md").write_text(SENTINEL)
    args = [a.format(d=files, out=out, outdir=outdir) for a in argv]
    return subprocess.run([KNEEWALKER, *args], capture_output=True, text=True, timeout=120, cwd=folder), out, outdir


def _problems(name: str, proc, out, outdir) -> list[str]:
    bad = []
    lines = proc.stderr.strip().splitlines()
    if proc.returncode != 2 or len(lines) != 1 or "Traceback" in proc.stderr:
        bad.append(f"{name}: exit {proc.returncode}, stderr {proc.stderr.strip()[-300:]!r}")
    if out.read_text() != SENTINEL or (outdir / "report.md").read_text() != SENTINEL:
        bad.append(f"{name}: an existing output file changed")
    leftovers = [p.name for p in out.parent.rglob(".*") if p.is_file()]
    if leftovers:
        bad.append(f"{name}: temporary files left behind: {leftovers}")
    return bad


#: The cases in groups, one test each: a run shows its progress, and each group's cases run 3 at a time (most of a
#: case is the interpreter starting).
GROUPS = 8


def test_there_are_enough_cases():
    assert len(CASES) >= 50
    assert len({name for name, _ in CASES}) == len(CASES)


# the first group in the fast subset, all of them in CI
@pytest.mark.parametrize("group", [0, *(pytest.param(g, marks=pytest.mark.slow) for g in range(1, GROUPS))])
def test_bad_invocations_are_one_line_and_exit_2(group, files, tmp_path):
    cases = CASES[group::GROUPS]
    with ThreadPoolExecutor(max_workers=3) as pool:
        runs = list(pool.map(lambda case: (case[0], *_run(case[1], files, tmp_path / case[0].replace(" ", "_"))),
                             cases))
    bad = [problem for name, proc, out, outdir in runs for problem in _problems(name, proc, out, outdir)]
    assert not bad, "\n".join(bad)


def test_a_plot_into_a_folder_fails_cleanly_and_leaves_no_temporary_file(files, tmp_path):
    (tmp_path / "adir.png").mkdir()
    proc = subprocess.run([KNEEWALKER, "simulate", "--controller", "ctm", "--gait", str(files / "gait.json"),
                           "--steps", "1", "--plot", str(tmp_path / "adir.png")],
                          capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1
    assert str(tmp_path / "adir.png") in proc.stderr
    assert [p.name for p in tmp_path.iterdir()] == ["adir.png"]
    assert list((tmp_path / "adir.png").iterdir()) == []
