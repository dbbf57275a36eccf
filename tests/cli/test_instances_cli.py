"""``orderbench generate``, ``info``, ``verify`` and ``plot-instance`` through cli.main."""

from __future__ import annotations

import hashlib
import json

import pytest

from orderbench.cli import main
from orderbench.generate import generate
from orderbench.instance_io import dumps_instance, read_instance, write_instance
from tests.bad_instance_files import BAD_FILES as BAD_INSTANCE_FILES


def one_error_line(capsys) -> str:
    """The single stderr line of a failed command (and nothing that looks like a traceback)."""
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("orderbench: error: ")
    return lines[0]


@pytest.fixture
def paper_file(tmp_path):
    return write_instance(generate("paper", 4, 0), tmp_path / "paper.json")


def write_json(path, obj):
    path.write_text(json.dumps(obj))
    return path


# --- generate ---------------------------------------------------------------------------------


def test_generate_one_file_matches_library(tmp_path, capsys):
    """-o FILE writes the generator's canonical bytes and says so."""
    out = tmp_path / "u.json"
    assert main(["generate", "--family", "uniform", "--n", "6", "--seed", "3", "-o", str(out)]) == 0
    assert out.read_bytes() == dumps_instance(generate("uniform", 6, 3)).encode()
    assert "wrote" in capsys.readouterr().out


def test_generate_count_uses_consecutive_seeds_and_generator_names(tmp_path, capsys):
    """--out-dir DIR --count K writes seeds S..S+K-1 under the generator's names."""
    assert main(["generate", "--family", "ring", "--n", "5", "--seed", "7", "--count", "3",
                 "--out-dir", str(tmp_path)]) == 0
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["ring-n5-s7.json", "ring-n5-s8.json", "ring-n5-s9.json"]
    assert read_instance(tmp_path / "ring-n5-s8.json").meta["seed"] == 8


def test_generate_twice_is_unchanged_and_refuses_to_overwrite_other_content(tmp_path, capsys):
    """Identical files are left alone; a different file is kept unless --force."""
    out = tmp_path / "x.json"
    base = ["generate", "--family", "uniform", "--n", "5", "-o", str(out)]
    assert main(base) == 0
    capsys.readouterr()
    assert main(base) == 0
    assert "unchanged" in capsys.readouterr().out
    assert main(base + ["--seed", "1"]) == 2
    assert "--force" in one_error_line(capsys)
    assert read_instance(out).meta["seed"] == 0
    assert main(base + ["--seed", "1", "--force"]) == 0
    assert read_instance(out).meta["seed"] == 1


def test_generate_checks_every_target_before_writing(tmp_path, capsys):
    """With --count, one conflicting file stops the run before any file is written."""
    (tmp_path / "uniform-n5-s1.json").write_text("{}")
    assert main(["generate", "--family", "uniform", "--n", "5", "--count", "3",
                 "--out-dir", str(tmp_path)]) == 2
    one_error_line(capsys)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["uniform-n5-s1.json"]


def test_generate_into_an_unwritable_place_is_one_line(tmp_path, capsys):
    """A target below a regular file cannot be written: one line, exit 2."""
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["generate", "--family", "uniform", "-o", str(blocker / "u.json")]) == 2
    assert "cannot be written" in one_error_line(capsys)


def test_generate_family_options(tmp_path, capsys):
    """--option KEY=VALUE passes family parameters and marks them in the name."""
    assert main(["generate", "--family", "near-parallel", "--n", "5", "--option", "band_rad=0.001",
                 "--out-dir", str(tmp_path)]) == 0
    inst = read_instance(tmp_path / "near-parallel-n5-s0-band_rad0.001.json")
    assert inst.meta["options"] == {"band_rad": 0.001}


@pytest.mark.parametrize("args, words", [
    (["--family", "uniform", "-o", "x.json", "--count", "2"], "--count 2 needs a directory for -o"),
    (["--family", "uniform", "--out-dir", ".", "--count", "0"], "--count must be >= 1"),
    (["--family", "paper", "--n", "5", "-o", "x.json"], "n = 4"),
    (["--family", "uniform", "--n", "0", "-o", "x.json"], "n must be >= 1"),
    (["--family", "uniform", "--seed", "-1", "-o", "x.json"], "--seed must be >= 0"),
    (["--family", "uniform", "--option", "spread", "-o", "x.json"], "KEY=VALUE"),
    (["--family", "uniform", "--option", "spread=0.1", "-o", "x.json"], "bad option"),
])
def test_generate_bad_arguments_exit_2_with_one_line(tmp_path, monkeypatch, capsys, args, words):
    """Bad generate arguments give one error line and exit status 2, writing nothing."""
    monkeypatch.chdir(tmp_path)
    assert main(["generate", *args]) == 2
    assert words in one_error_line(capsys)
    assert not (tmp_path / "x.json").exists()


def test_generate_unknown_family_is_an_argparse_error(capsys):
    """An unknown --family is rejected by the parser (exit 2, choices listed)."""
    with pytest.raises(SystemExit) as exc:
        main(["generate", "--family", "grid", "-o", "x.json"])
    assert exc.value.code == 2
    assert "invalid choice" in capsys.readouterr().err


# --- info -------------------------------------------------------------------------------------


def test_info_text_reports_conditioning_and_hashes(paper_file, capsys):
    """info prints n, family, both hashes, the smallest gap, the largest |u_ij|, feasibility."""
    assert main(["info", str(paper_file)]) == 0
    out = capsys.readouterr().out
    inst = read_instance(paper_file)
    for words in ["agents (n)                4", "family                    paper (seed 0",
                  inst.content_sha256(), hashlib.sha256(paper_file.read_bytes()).hexdigest(),
                  "smallest orientation gap  0.23 rad (agents 1, 3)", "largest |u_ij|",
                  "pairs that cannot meet    none", "no-propagation            feasible"]:
        assert words in out


def test_info_json_lines_one_object_per_file(tmp_path, paper_file, capsys):
    """--json prints one JSON object per file with the conditioning numbers."""
    par = write_instance(generate("near-parallel", 6, 1), tmp_path / "np.json")
    assert main(["info", "--json", str(paper_file), str(par)]) == 0
    docs = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [d["name"] for d in docs] == ["paper-n4-s0", "near-parallel-n6-s1"]
    c = docs[1]["conditioning"]
    assert c["smallest_orientation_gap_rad"] < 0.01
    assert c["largest_meeting_norm"] > 100
    assert docs[0]["content_sha256"] == read_instance(paper_file).content_sha256()
    assert docs[0]["problems"]["propagation"]["feasible"] is True


def test_info_lists_pairs_that_cannot_meet_and_infeasibility(tmp_path, capsys):
    """Parallel pairs are listed, and the infeasible problem says why."""
    path = write_json(tmp_path / "par.json", {"positions": [[0, 0], [1, 0], [0, 1], [0, 1]],
                                              "orientations": [0.5, 0.5, 2.0, 1.0]})
    assert main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "pairs that cannot meet    0-1" in out
    assert "co-located pairs          2-3 (degenerate" in out
    assert "no-propagation            infeasible: agents [1]" in out
    assert "propagation               feasible" in out


@pytest.mark.parametrize("text, field, words", BAD_INSTANCE_FILES)
def test_bad_instance_files_exit_2_naming_file_and_field(tmp_path, capsys, text, field, words):
    """Every kind of bad file: one line naming file and field, exit status 2, no traceback."""
    path = tmp_path / "bad.json"
    path.write_text(text)
    assert main(["info", str(path)]) == 2
    line = one_error_line(capsys)
    assert str(path) in line and words in line
    if field:
        assert f"field '{field}'" in line


def test_missing_instance_file_exit_2(tmp_path, capsys):
    """A file that does not exist is one line and exit status 2."""
    assert main(["info", str(tmp_path / "nope.json")]) == 2
    assert "no such file" in one_error_line(capsys)


# --- verify -----------------------------------------------------------------------------------


def test_verify_valid_prints_recomputed_cost(tmp_path, paper_file, capsys):
    """A valid solution: exit 0 and the verifier's cost (the file's own claim is shown too)."""
    sol = write_json(tmp_path / "s.json", {"problem": "propagation", "instance": "paper-n4-s0",
                                           "meetings": [[0, 2], [2, 1], [2, 3]], "cost": 1.0})
    assert main(["verify", str(paper_file), str(sol)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("valid propagation solution of paper-n4-s0: 3 meetings, cost 0.81272997")
    assert "(the file says 1.0)" in out


def test_verify_json_and_bare_list(tmp_path, paper_file, capsys):
    """--json prints the verdict; a bare list of meetings needs --problem."""
    sol = write_json(tmp_path / "s.json", [[0, 2], [0, 1], [0, 3]])
    assert main(["verify", str(paper_file), str(sol)]) == 2
    assert "--problem" in one_error_line(capsys)
    assert main(["verify", str(paper_file), str(sol), "--problem", "no-propagation", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["valid"] is True and doc["cost"] == pytest.approx(0.9051897573099477)


@pytest.mark.parametrize("problem, meetings, rule, step", [
    ("propagation", [[0, 2], [2, 2], [2, 3]], "self-meeting", 2),
    ("propagation", [[0, 2], [3, 1], [2, 3]], "informer-not-informed", 2),
    ("propagation", [[0, 2], [2, 1], [2, 1]], "duplicate-informee", 3),
    ("propagation", [[0, 2], [2, 1]], "agent-missing", None),
    ("propagation", [[0, 2], [2, 1], [2, 3], [0, 1]], "wrong-length", None),
    ("propagation", [[0, 4], [2, 1], [2, 3]], "index-out-of-range", 1),
    ("propagation", [[0, "x"], [2, 1], [2, 3]], "malformed", 1),
    ("no-propagation", [[0, 2], [2, 1], [0, 3]], "informer-not-agent-0", 2),
])
def test_verify_invalid_names_rule_and_step_exit_1(tmp_path, paper_file, capsys,
                                                     problem, meetings, rule, step):
    """A broken rule: exit 1 with the rule and step in one line (and in --json)."""
    sol = write_json(tmp_path / "s.json", {"meetings": meetings})
    assert main(["verify", str(paper_file), str(sol), "--problem", problem]) == 1
    line = one_error_line(capsys)
    assert f"invalid solution: {rule}: " in line
    if step is not None:
        assert f"step {step}:" in line
    assert main(["verify", str(paper_file), str(sol), "--problem", problem, "--json"]) == 1
    doc = json.loads(capsys.readouterr().out)
    assert (doc["valid"], doc["rule"], doc["step"]) == (False, rule, step)


def test_verify_pair_that_cannot_meet_exit_1(tmp_path, capsys):
    """Meeting a parallel agent is the cannot-meet rule."""
    inst = write_json(tmp_path / "i.json", {"positions": [[0, 0], [1, 0], [0, 1]],
                                            "orientations": [0.5, 0.5, 2.0]})
    sol = write_json(tmp_path / "s.json", {"meetings": [[0, 2], [0, 1]]})
    assert main(["verify", str(inst), str(sol), "--problem", "propagation"]) == 1
    assert "cannot-meet: step 2" in one_error_line(capsys)


@pytest.mark.parametrize("text, words", [
    ("{", "invalid JSON"),
    ('{"problem": "propagation"}', "field 'meetings': is missing"),
    ('{"problem": "propagation", "status": "timeout", "meetings": null}', "field 'meetings': is null"),
    ('{"problem": "gathering", "meetings": []}', "field 'problem'"),
    ("3", "top level"),
])
def test_verify_bad_solution_files_exit_2(tmp_path, paper_file, capsys, text, words):
    """A solution file that cannot be read: one line naming file and field, exit 2."""
    sol = tmp_path / "s.json"
    sol.write_text(text)
    assert main(["verify", str(paper_file), str(sol)]) == 2
    line = one_error_line(capsys)
    assert str(sol) in line and words in line


def test_verify_bad_instance_file_exit_2(tmp_path, capsys):
    """The instance file is checked too: exit 2 naming it."""
    inst = tmp_path / "i.json"
    inst.write_text('{"positions": [[0, 0]], "orientations": [NaN]}')
    sol = write_json(tmp_path / "s.json", {"problem": "propagation", "meetings": []})
    assert main(["verify", str(inst), str(sol)]) == 2
    assert "field 'orientations'" in one_error_line(capsys)


def test_verify_warns_about_a_mismatched_instance_name(tmp_path, paper_file, capsys):
    """A result recorded for another instance is still checked, with a warning."""
    sol = write_json(tmp_path / "s.json", {"problem": "propagation", "instance": "other",
                                           "meetings": [[0, 2], [2, 1], [2, 3]]})
    assert main(["verify", str(paper_file), str(sol)]) == 0
    assert "warning" in capsys.readouterr().err


# --- plot-instance ----------------------------------------------------------------------------


@pytest.mark.parametrize("suffix, magic", [(".png", b"\x89PNG"), (".svg", b"<?xml")])
def test_plot_instance_writes_image(tmp_path, paper_file, capsys, suffix, magic):
    """plot-instance writes a PNG or SVG file."""
    out = tmp_path / f"fig{suffix}"
    assert main(["plot-instance", str(paper_file), "-o", str(out), "--dpi", "40"]) == 0
    assert out.read_bytes().startswith(magic)
    assert str(out) in capsys.readouterr().out


def test_plot_instance_with_a_solution(tmp_path, paper_file, capsys):
    """--solution draws a valid solution; an invalid one is refused with its rule (exit 1)."""
    good = write_json(tmp_path / "g.json", {"meetings": [[0, 2], [2, 1], [2, 3]]})
    out = tmp_path / "fig.png"
    assert main(["plot-instance", str(paper_file), "-o", str(out), "--solution", str(good),
                 "--dpi", "40"]) == 0
    assert out.stat().st_size > 0
    bad = write_json(tmp_path / "b.json", {"meetings": [[0, 2], [2, 2], [2, 3]]})
    assert main(["plot-instance", str(paper_file), "-o", str(tmp_path / "b.png"),
                 "--solution", str(bad)]) == 1


def test_plot_instance_bad_suffix_and_bad_file(tmp_path, paper_file, capsys):
    """An unknown image type or an unreadable instance: one line, exit 2, nothing written."""
    assert main(["plot-instance", str(paper_file), "-o", str(tmp_path / "fig.bmp")]) == 2
    assert "unknown image type" in one_error_line(capsys)
    bad = tmp_path / "bad.json"
    bad.write_text("{")
    assert main(["plot-instance", str(bad), "-o", str(tmp_path / "fig.png")]) == 2
    assert "invalid JSON" in one_error_line(capsys)
    assert not (tmp_path / "fig.png").exists()
