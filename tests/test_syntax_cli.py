"""``cbdsl parse``, ``fmt`` and ``check``: output, exit codes, error format, and light imports."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from cbdsl.cli.app import main

ROOT = Path(__file__).resolve().parent.parent
EXPERIMENT1 = ROOT / "policies" / "experiment1.cb"
EXPERIMENT2 = ROOT / "policies" / "experiment2.cb"


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err
    return code, out, err


@pytest.fixture
def messy(tmp_path: Path) -> Path:
    path = tmp_path / "messy.cb"
    path.write_text(
        "robot pioneer2_edubot\nworld experiment1\nmain = a<|(b<|c) -> d  # keep me\n"
        "a = M^<Base , Manip>phi\nb = H^<Base>phi(B)\nc = H^<Manip>phi(line)\nd = G^<Gripper>phi\n",
        encoding="utf-8",
    )
    return path


def test_parse_prints_an_outline(capsys) -> None:
    code, out, _ = run(capsys, "parse", str(EXPERIMENT1))
    assert code == 0
    assert out.splitlines()[0] == f"policy {EXPERIMENT1}"
    assert "controller H^<Base>φ(B, hold=ee)" in out and "subject_to ◁" in out


def test_parse_json_is_the_typed_tree(capsys) -> None:
    code, out, _ = run(capsys, "parse", str(EXPERIMENT2), "--json")
    assert code == 0
    data = json.loads(out)
    assert data["kind"] == "policy" and data["file"] == str(EXPERIMENT2)
    main_decl = next(s for s in data["statements"] if s["kind"] == "main")
    assert main_decl["body"]["kind"] == "sequence"
    assert [link["op"] for link in main_decl["body"]["links"]][:2] == ["retry", "then"]
    assert main_decl["span"]["line"] >= 1


def test_parse_expr(capsys) -> None:
    code, out, _ = run(capsys, "parse", "--expr", "a <| b ; c", "--json")
    assert code == 0 and json.loads(out)["kind"] == "concurrent"
    code, out, _ = run(capsys, "parse", "--expr", "a <| b", "--ascii")
    assert out.splitlines()[0].startswith("subject_to <|")


@pytest.mark.parametrize(
    "argv",
    [
        ["parse"],
        ["parse", "x.cb", "--expr", "a"],
        ["fmt"],
        ["check"],
        ["fmt", "--expr", "a", "--write"],
        ["check", "--expr", "a\udcff"],
    ],
)
def test_usage_errors_exit_two(capsys, argv: list[str]) -> None:
    code, _, err = run(capsys, *argv)
    assert code == 2 and "error:" in err


def test_fmt_check_and_write_are_exclusive(capsys) -> None:
    with pytest.raises(SystemExit) as info:
        main(["fmt", "--check", "--write", "x.cb"])
    assert info.value.code == 2
    assert "not allowed with" in capsys.readouterr().err


def test_missing_and_unreadable_files_exit_two(capsys, tmp_path: Path) -> None:
    code, _, err = run(capsys, "parse", str(tmp_path / "nope.cb"))
    assert code == 2 and "no such file" in err
    binary = tmp_path / "bin.cb"
    binary.write_bytes(b"\xff\xfe\x00main")
    code, _, err = run(capsys, "check", str(binary))
    assert code == 2 and "not UTF-8" in err
    code, _, err = run(capsys, "fmt", str(tmp_path))
    assert code == 2 and "is a folder" in err


def test_syntax_error_format_with_caret(capsys, tmp_path: Path) -> None:
    bad = tmp_path / "x.cb"
    bad.write_text("robot r\nworld w\nmain = H^<Base>φ H^<Manip>φ\n", encoding="utf-8")
    code, _, err = run(capsys, "parse", str(bad))
    assert code == 1
    lines = err.splitlines()
    assert lines[0].startswith(f"{bad}:3:18: error: expected an operator (◁, ;, → or ⇌)")
    assert "after 'H^<Base>φ'" in lines[0]
    assert lines[1] == "    main = H^<Base>φ H^<Manip>φ"
    assert lines[2] == "                     ^"
    assert lines[3].startswith("  expected: '◁', ';', '→', '⇌'")


def test_fmt_prints_canonical_text(capsys, messy: Path) -> None:
    code, out, _ = run(capsys, "fmt", str(messy))
    assert code == 0
    assert "main = a ◁ b ◁ c → d  # keep me\n" in out
    assert "a = M^<Base,Manip>φ\n" in out
    code, out, _ = run(capsys, "fmt", str(messy), "--ascii")
    assert "main = a <| b <| c -> d  # keep me\n" in out and out.isascii()


def test_fmt_expr(capsys) -> None:
    code, out, _ = run(capsys, "fmt", "--expr", "(a<|b)<|(c<|d)")
    assert (code, out) == (0, "(a ◁ b) ◁ c ◁ d\n")
    code, out, _ = run(capsys, "fmt", "--expr", "a ◁ (b ; c)", "--ascii")
    assert out == "a <| (b ; c)\n"
    code, _, err = run(capsys, "fmt", "--expr", "a ◁")
    assert code == 1 and err.startswith("<expr>:1:4: error: expected a composition")


def test_fmt_check_names_the_files_that_would_change(capsys, messy: Path) -> None:
    code, _, err = run(capsys, "fmt", "--check", str(EXPERIMENT1), str(messy))
    assert code == 1
    assert err.strip() == f"would reformat {messy}"
    code, _, err = run(capsys, "fmt", "--check", str(EXPERIMENT1), str(EXPERIMENT2))
    assert (code, err) == (0, "")


def test_fmt_write_rewrites_in_place(capsys, messy: Path) -> None:
    before = messy.read_text(encoding="utf-8")
    code, _, err = run(capsys, "fmt", "--write", str(messy))
    assert code == 0 and f"reformatted {messy}" in err
    after = messy.read_text(encoding="utf-8")
    assert after != before and "# keep me" in after
    code, _, _ = run(capsys, "fmt", "--check", str(messy))
    assert code == 0
    code, _, err = run(capsys, "fmt", "--write", str(messy))
    assert (code, err) == (0, "")  # nothing to do the second time
    code, _, _ = run(capsys, "fmt", "--write", "--ascii", str(messy))
    assert messy.read_text(encoding="utf-8").isascii()


def test_fmt_keeps_going_after_a_file_that_does_not_parse(
    capsys, messy: Path, tmp_path: Path
) -> None:
    bad = tmp_path / "bad.cb"
    bad.write_text("main = (\n", encoding="utf-8")
    code, out, err = run(capsys, "fmt", str(bad), str(messy))
    assert code == 1 and f"{bad}:1:9: error:" in err and "main = a ◁ b ◁ c → d" in out


def test_check_is_quiet_on_good_policies(capsys) -> None:
    policies = sorted(str(p) for p in (ROOT / "policies").glob("*.cb") if p.stem != "hierarchy")
    code, out, err = run(capsys, "check", *policies)
    assert (code, out, err) == (0, "", "")


def test_the_thesis_hierarchy_warns_of_shared_actuators(capsys) -> None:
    """4.1.3.1 runs H and M on the manipulator concurrently: legal, but their steps add."""
    code, out, err = run(capsys, "check", str(ROOT / "policies" / "hierarchy.cb"))
    assert code == 0 and out == ""
    assert err.count("warning:") == 1 and "write the same actuators" in err


def test_check_reports_every_problem_in_every_file(capsys, tmp_path: Path) -> None:
    one = tmp_path / "one.cb"
    one.write_text("robot r\nworld w\nf = f\nmain = g → Q^<B>φ\n", encoding="utf-8")
    two = tmp_path / "two.cb"
    two.write_text("robot r\nmain = a b\nx = (\n", encoding="utf-8")
    code, _, err = run(capsys, "check", str(one), str(two), str(tmp_path / "gone.cb"))
    assert code == 2  # an unreadable file is an I/O problem
    assert f"{one}:3:1: error: definition 'f' uses itself" in err
    assert f"{one}:4:8: error: undefined name 'g'" in err
    assert f"{one}:4:12: error: unknown controller type 'Q'" in err
    assert f"{two}:2:10: error: expected an operator" in err
    assert f"{two}:3:6: error: expected a composition" in err
    assert "no such file" in err
    assert err.strip().endswith("errors, 1 warning in 3 files")
    code, _, _ = run(capsys, "check", str(one), str(two))
    assert code == 1


def test_check_warnings_alone_do_not_fail(capsys, tmp_path: Path) -> None:
    f = tmp_path / "w.cb"
    f.write_text(
        "robot pioneer2_edubot\nworld experiment2\nunused = G^<Gripper>φ(open)\n"
        "main = G^<Gripper>φ(close)\n",
        encoding="utf-8",
    )
    code, _, err = run(capsys, "check", str(f))
    assert code == 0 and "warning: definition 'unused' is never used by main" in err


def test_check_expr(capsys) -> None:
    code, _, err = run(capsys, "check", "--expr", "H^<Base>φ ◁ Q^<Manip>φ")
    assert code == 1 and "<expr>:1:13: error: unknown controller type 'Q'" in err
    assert "valid choices: G, H, M" in err
    code, _, _ = run(capsys, "check", "--expr", "H^<Base>φ ◁ M^<Base,Manip>φ")
    assert code == 0


def test_check_and_fmt_import_neither_pinocchio_nor_numba() -> None:
    probe = (
        "import sys\n"
        "from cbdsl.cli.app import main\n"
        f"codes = [main(['check', {str(EXPERIMENT2)!r}]),"
        f" main(['fmt', '--check', {str(EXPERIMENT2)!r}]),"
        f" main(['parse', '--json', {str(EXPERIMENT1)!r}])]\n"
        "heavy = ('pinocchio', 'numba', 'pymunk', 'matplotlib', 'scipy')\n"
        "print(codes, sorted({m.split('.')[0] for m in sys.modules} & set(heavy)))\n"
    )
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
    }
    out = subprocess.run(
        [sys.executable, "-c", probe],
        capture_output=True,
        text=True,
        env=env,
        cwd=ROOT,
        check=False,
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "[0, 0, 0] []"


def test_the_console_entry_point_runs_check_in_a_fresh_process(tmp_path: Path) -> None:
    bad = tmp_path / "bad.cb"
    bad.write_text("main = ◁◁\n", encoding="utf-8")
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
    }
    out = subprocess.run(
        [sys.executable, "-m", "cbdsl", "check", str(bad)],
        capture_output=True,
        text=True,
        env=env,
        check=False,
    )
    assert out.returncode == 1 and "Traceback" not in out.stderr
    assert f"{bad}:1:8: error:" in out.stderr


def _json_of_parse(cache: str) -> subprocess.CompletedProcess[str]:
    env = {
        **os.environ,
        "CBDSL_CACHE_DIR": cache,
        "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
    }
    return subprocess.run(
        [sys.executable, "-m", "cbdsl", "parse", "--json", str(EXPERIMENT2)],
        capture_output=True,
        text=True,
        env=env,
        check=False,
    )


class _Planted:
    """A pickle that, when loaded, creates the file it names (standing for any code)."""

    def __init__(self, marker: Path) -> None:
        self.marker = str(marker)

    def __reduce__(self) -> tuple[object, tuple[str, str]]:
        return (open, (self.marker, "w"))


def test_a_pickle_planted_in_the_cache_folder_is_never_loaded(tmp_path: Path) -> None:
    import pickle

    import lark

    cache = tmp_path / "cache"
    cache.mkdir()
    marker = tmp_path / "executed"
    planted = b"0\n" + pickle.dumps(_Planted(marker))
    # where the parser tables were once cached (lark loads such a file's first pickle
    # before it checks anything), and a few other names a cache might use
    version = f"{sys.version_info[0]}{sys.version_info[1]}"
    names = [f"grammar-lark{lark.__version__}-py{version}.pickle", "grammar.pickle", "tables.pkl"]
    for name in names:
        (cache / name).write_bytes(planted)
    before = sorted(p.name for p in cache.iterdir())
    first = _json_of_parse(str(cache))
    again = _json_of_parse(str(cache))
    assert not marker.exists()
    assert first.returncode == 0 and json.loads(first.stdout)["kind"] == "policy"
    assert again.stdout == first.stdout
    assert sorted(p.name for p in cache.iterdir()) == before  # nothing written there either
    blocked = tmp_path / "not-a-folder"
    blocked.write_text("", encoding="utf-8")
    without = _json_of_parse(str(blocked / "cache"))  # no cache folder at all: the same result
    assert without.returncode == 0 and without.stdout == first.stdout


# ---- one file's failure does not stop the others; files that are not policies ------------


def test_check_goes_on_after_a_file_fails_and_prints_the_summary(capsys, tmp_path: Path) -> None:
    binary = tmp_path / "binary.cb"
    binary.write_bytes(b"robot r\nmain = \xff\n")
    broken = tmp_path / "broken.cb"
    broken.write_text("robot pioneer2_edubot\nworld experiment1\nmain = a ◁\n", encoding="utf-8")
    code, _, err = run(capsys, "check", str(binary), str(broken), str(EXPERIMENT1))
    assert code == 2  # the worst: an unreadable file
    assert f"cannot read {binary}: not UTF-8 text" in err
    assert f"{broken}:3:11: error: expected a composition" in err
    assert err.splitlines()[-1] == "2 errors, 0 warnings in 3 files"


def test_an_internal_error_in_one_file_leaves_the_others_checked(
    capsys, monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    from cbdsl.binding import checks

    real = checks.check_with_binding

    def with_a_bug(policy):  # a bug that shows on one file only
        if policy.file.endswith("bug.cb"):
            raise RuntimeError("a bug")
        return real(policy)

    monkeypatch.setattr(checks, "check_with_binding", with_a_bug)
    bug = tmp_path / "bug.cb"
    bug.write_text(EXPERIMENT1.read_text(encoding="utf-8"), encoding="utf-8")
    broken = tmp_path / "broken.cb"
    broken.write_text("robot pioneer2_edubot\nworld experiment1\nmain = a ◁\n", encoding="utf-8")
    code, _, err = run(capsys, "check", str(bug), str(broken))
    assert code == 70
    assert f"cbdsl: internal error checking {bug}: RuntimeError: a bug" in err
    assert f"{broken}:3:11: error:" in err
    assert err.splitlines()[-1] == "2 errors, 0 warnings in 2 files"


def test_run_refuses_a_policy_that_is_not_utf8_as_check_does(capsys, tmp_path: Path) -> None:
    binary = tmp_path / "binary.cb"
    binary.write_bytes(EXPERIMENT1.read_bytes() + b"# \xff\n")
    for command in ("run", "check", "parse", "fmt"):
        code, _, err = run(capsys, command, str(binary))
        assert code == 2, command
        assert f"cannot read {binary}: not UTF-8 text (invalid start byte at byte" in err


def _not_policies(tmp_path: Path) -> dict[str, tuple[Path, str]]:
    from cbdsl.source import MAX_SOURCE_BYTES

    fifo = tmp_path / "fifo.cb"
    os.mkfifo(fifo)  # opening it to read would wait for a writer
    large = tmp_path / "large.cb"
    with large.open("wb") as f:
        f.truncate(MAX_SOURCE_BYTES + 1)  # sparse: nothing written
    folder = tmp_path / "folder.cb"
    folder.mkdir()
    return {
        "device": (Path("/dev/zero"), "is not a regular file"),
        "fifo": (fifo, "is not a regular file"),
        "folder": (folder, "is a folder, not a policy file"),
        "large": (large, f"may hold at most {MAX_SOURCE_BYTES} bytes (16 MiB)"),
    }


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="FIFOs are POSIX")
@pytest.mark.parametrize("kind", ["device", "fifo", "folder", "large"])
def test_files_that_are_not_policies_are_refused_before_reading(
    capsys, tmp_path: Path, kind: str
) -> None:
    path, said = _not_policies(tmp_path)[kind]
    for command in ("check", "parse", "fmt", "run"):
        code, _, err = run(capsys, command, str(path))
        assert code == 2 and f"{path} " in err and said in err, (command, err)


# ---- numbers too large for what reads them ---------------------------------------------------


@pytest.mark.parametrize(
    ("literal", "said"),
    [
        ("9" * 5000, "the number 999999999999… is too long"),  # past Python's int-from-text limit
        ("9" * 400, "the number 999999999999… is too large"),  # no float holds it
        ("1e999", "the number 1e999 is too large"),
        ("-1.5e400", "the number -1.5e400 is too large"),
    ],
)
def test_huge_number_literals_are_located_errors(
    capsys, tmp_path: Path, literal: str, said: str
) -> None:
    policy = tmp_path / "huge.cb"
    policy.write_text(
        f"robot pioneer2_edubot\nworld experiment1\nmain = H^<Base>φ(B, k={literal})\n",
        encoding="utf-8",
    )
    for command in ("check", "parse", "fmt", "run"):
        code, _, err = run(capsys, command, str(policy))
        assert code == 1 and f"{policy}:3:23: error: {said}" in err, (command, err[:300])
    code, _, err = run(capsys, "check", "--expr", f"H^<Base>φ({literal})")
    assert code == 1 and f"<expr>:1:11: error: {said}" in err


def test_a_timeout_that_overflows_in_seconds_is_an_error(capsys, tmp_path: Path) -> None:
    policy = tmp_path / "long.cb"
    policy.write_text(
        "robot pioneer2_edubot\nworld experiment1\n"
        "main = H^<Base>φ(B) → H^<Base>φ(B) @ {timeout = 1e307 min}\n",
        encoding="utf-8",
    )
    code, _, err = run(capsys, "check", str(policy))
    assert code == 1 and f"{policy}:3:49: error: this timeout is too long" in err
