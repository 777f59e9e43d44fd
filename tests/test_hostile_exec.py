"""Nothing in a policy, world, robot or URDF file is ever executed."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

import cbdsl
from cbdsl.cli.app import main
from cbdsl.paths import data_dir

PACKAGE = Path(cbdsl.__file__).resolve().parent
#: The modules that read user files, parse them and check them.
READERS = [
    PACKAGE / "datafile.py",
    PACKAGE / "source.py",
    *sorted((PACKAGE / "robot").glob("*.py")),
    *sorted((PACKAGE / "world").glob("*.py")),
    *sorted((PACKAGE / "syntax").glob("*.py")),
    *sorted((PACKAGE / "binding").glob("*.py")),
    *sorted((PACKAGE / "repl").glob("*.py")),
]
_DANGEROUS = re.compile(
    r"\beval\(|\bexec\(|\bcompile\([^)]*['\"]exec|\bpickle\.loads?\(|\bmarshal\.|"
    r"\byaml\.|os\.system\(|\bsubprocess\.|\b__import__\(|shell=True"
)
#: Reviewed exceptions: (module, what it does).
ALLOWED: dict[tuple[str, str], str] = {}


def test_no_reader_evaluates_or_unpickles_input() -> None:
    found = []
    for path in READERS:
        if (path.parent.name, path.name) in ALLOWED:
            continue
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            code = line.split("#", 1)[0]
            if _DANGEROUS.search(code):
                found.append(f"{path.relative_to(PACKAGE)}:{n}: {line.strip()}")
    assert found == []


PAYLOAD = "__import__('os').system('touch {marker}')"


@pytest.mark.parametrize("where", ["world", "robot", "urdf", "policy"])
def test_code_in_a_file_is_data(tmp_path: Path, where: str, capsys) -> None:
    marker = tmp_path / "ran"
    payload = PAYLOAD.format(marker=marker)
    world = (data_dir("policies") / "worlds" / "experiment1.toml").read_text(encoding="utf-8")
    robot = (data_dir("robots") / "pioneer2_edubot.toml").read_text(encoding="utf-8")
    urdf = (data_dir("robots") / "pioneer2_edubot.urdf").read_text(encoding="utf-8")
    if where == "world":
        world = world.replace('description = "', f'description = "{payload}')
        world += f'\n[targets.x]\nbase = [1, 1]\n"{payload}" = 1\n'
    elif where == "robot":
        robot = robot.replace('title = "', f'title = "{payload}')
    elif where == "urdf":
        urdf = urdf.replace("<robot ", f"<?python {payload} ?>\n<robot ", 1)
        urdf = urdf.replace('name="theta1"', f'name="theta1" extra="{payload}"')
    (tmp_path / "w.toml").write_text(world, encoding="utf-8")
    (tmp_path / "r.toml").write_text(robot, encoding="utf-8")
    (tmp_path / "pioneer2_edubot.urdf").write_text(urdf, encoding="utf-8")
    policy = f'robot "{tmp_path / "r.toml"}"\nworld "{tmp_path / "w.toml"}"\n'
    policy += "main = H^<Base>φ(B)\n"
    if where == "policy":
        policy += f"# {payload}\nmain = H^<Base>φ({payload})\n"
    (tmp_path / "p.cb").write_text(policy, encoding="utf-8")
    for argv in (["check", str(tmp_path / "p.cb")], ["robot", "show", str(tmp_path / "r.toml")]):
        main(argv)
    main(["world", "show", str(tmp_path / "w.toml")])
    capsys.readouterr()
    assert not marker.exists()
