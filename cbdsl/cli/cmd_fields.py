"""``cbdsl field relax``: relax a harmonic field on a standard scenario or on saved masks.

    cbdsl field relax maze                 # the 49 × 49 spiral maze
    cbdsl field relax arm --k 0.5          # the thesis arm grid, Dirichlet/Neumann blend
    cbdsl field relax --masks masks.npz    # arrays 'obstacles' and 'goals' (bool),
                                           # optional 'lower' and 'upper' (grid ranges)

Prints the relaxation report and the completeness report (``--json`` for one
JSON object). Exits 0 when the field is converged and complete, 1 when it is not
(an empty or unreachable goal set, say) or the input is wrong, 2 when a file
cannot be read.
"""

from __future__ import annotations

import argparse
import json

__all__ = ["register"]

_SCENARIOS = ("arm", "base", "corridor", "maze", "serpentine", "tiago")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("field", help="relax harmonic potential fields")
    fsub = p.add_subparsers(dest="field_command", metavar="ACTION")
    fsub.required = True
    r = fsub.add_parser("relax", help="relax a field and check its completeness")
    r.add_argument("scenario", nargs="?", choices=_SCENARIOS, help="a standard scenario")
    r.add_argument("--masks", metavar="FILE.npz", help="obstacle and goal masks to relax instead")
    r.add_argument("--omega", type=float, help="SOR factor in (0, 2); default automatic")
    r.add_argument("--tol", type=float, help="relative residual tolerance (default 1e-9)")
    r.add_argument("--k", type=float, help="Dirichlet weight of the boundary blend, in [0, 1]")
    r.add_argument("--max-sweeps", type=int, help="bound on the sweeps")
    r.add_argument("--json", action="store_true", help="print one JSON object")
    r.set_defaults(handler=run)


def _settings(args: argparse.Namespace):  # -> RelaxSettings
    from cbdsl.fields.settings import RelaxSettings

    given = {
        "omega": args.omega,
        "tol": args.tol,
        "boundary_k": args.k,
        "max_sweeps": args.max_sweeps,
    }
    return RelaxSettings(**{k: v for k, v in given.items() if v is not None})


def _load_masks(path: str):  # -> Scenario
    import numpy as np

    from cbdsl.errors import CbdslIOError, ParameterError
    from cbdsl.fields.grid import GridSpec
    from cbdsl.fields.scenarios import Scenario

    try:
        data = np.load(path, allow_pickle=False)
    except FileNotFoundError:
        raise CbdslIOError(f"no such file: {path}") from None
    except (OSError, ValueError) as exc:
        raise CbdslIOError(f"cannot read {path} as a numpy .npz archive: {exc}") from None
    with data:
        missing = [k for k in ("obstacles", "goals") if k not in data.files]
        if missing:
            raise ParameterError(
                f"{path} has no array {missing[0]!r}",
                expected=("arrays 'obstacles' and 'goals' (bool), optional 'lower' and 'upper'",),
            )
        obstacles = np.asarray(data["obstacles"])
        goals = np.asarray(data["goals"])
        n = obstacles.ndim
        lower = tuple(float(v) for v in data["lower"]) if "lower" in data.files else (0.0,) * n
        upper = (
            tuple(float(v) for v in data["upper"])
            if "upper" in data.files
            else tuple(float(c) for c in obstacles.shape)
        )
    grid = GridSpec(cells=tuple(int(c) for c in obstacles.shape), lower=lower, upper=upper)
    start = (0,) * n
    return Scenario(name=path, grid=grid, obstacles=obstacles, goals=goals, start=start)


def run(args: argparse.Namespace) -> int:
    from cbdsl.errors import UsageError
    from cbdsl.fields.completeness import check_completeness
    from cbdsl.fields.field import HarmonicField
    from cbdsl.fields.scenarios import SCENARIOS

    if (args.scenario is None) == (args.masks is None):
        raise UsageError(
            "give either a scenario or --masks FILE.npz", choices=[*_SCENARIOS, "--masks"]
        )
    scenario = _load_masks(args.masks) if args.masks else SCENARIOS[args.scenario]()
    settings = _settings(args)
    field = HarmonicField(scenario.grid, settings)
    field.set_masks(scenario.obstacles, scenario.goals)
    report = field.relax(warm=False)
    completeness = check_completeness(field)
    ok = report.converged and report.complete and completeness.complete
    if args.json:
        out = {
            "scenario": scenario.name,
            "cells": list(scenario.grid.cells),
            "relax": report.model_dump(),
            "completeness": {**completeness.model_dump(), "complete": completeness.complete},
        }
        print(json.dumps(out, indent=2))
        return 0 if ok else 1
    cells = " × ".join(str(c) for c in scenario.grid.cells)
    print(f"{scenario.name}: {cells} cells, boundary k = {settings.boundary_k:g}")
    print(
        f"  relaxed in {report.seconds * 1e3:.2f} ms, {report.sweeps} sweeps ({report.method}"
        f"{', per-cell exponents' if report.extended else ''}), relative residual "
        f"{report.residual:.2e}"
    )
    c = completeness
    print(
        f"  reachable {c.reachable}, unreachable {c.unreachable}, obstacles {c.obstacles}, "
        f"goals {c.goals}; saddle cells {c.saddles}, stuck {c.stuck}; "
        f"longest descent {c.longest_descent} steps"
    )
    print(f"  {'complete' if ok else 'NOT complete: ' + (report.reason or 'descent fails')}")
    return 0 if ok else 1
