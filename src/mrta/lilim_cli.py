"""``mrta import lilim`` and ``mrta export lilim``: the Li & Lim benchmark in and out.

Thin: parsing, checking and writing live in :mod:`mrta.lilim`.
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path
from typing import Any

from mrta.argtypes import non_negative_int, positive_float
from mrta.errors import InputError
from mrta.io import check_output_file


def cmd_import_lilim(args: argparse.Namespace) -> int:
    """``mrta import lilim FILE.txt --out inst.json``."""
    from mrta.lilim import read_lilim_data, to_problem, write_lilim_json

    check_output_file(args.out, "--out")
    data = read_lilim_data(args.file)
    problem = to_problem(data)
    write_lilim_json(args.out, data)
    print(
        f"{data.name}: {problem.num_tasks} tasks (pickup-delivery pairs), {data.num_vehicles} "
        f"robots of capacity {data.capacity:g}, shift until {data.depot.latest:g}; "
        f"written to {args.out}"
    )
    return 0


def cmd_export_lilim(args: argparse.Namespace) -> int:
    """``mrta export lilim INSTANCE PLAN --out X.sol``: SINTEF routes, checked when written."""
    from mrta.lilim import (
        check_solution,
        read_instance_with_nodes,
        read_lilim_data,
        sol_routes,
        write_sol,
    )
    from mrta.loaders import load_plan_data

    check_output_file(args.out, "--out")
    problem, ids, data = read_instance_with_nodes(args.instance)
    if ids is None:
        raise InputError(
            f"instance {args.instance!r} holds no Li & Lim node ids: give the .txt file or the "
            "JSON written by mrta import lilim"
        )
    plan, meta = load_plan_data(problem, args.plan)
    routes = sol_routes(problem, {r.id: plan.stops(r.id) for r in problem.robots}, ids)
    solver = meta.get("solver") if isinstance(meta.get("solver"), str) else "mrta"
    write_sol(args.out, routes, problem.name, f"mrta {solver}")
    print(f"{len(routes)} routes written to {args.out}")
    if args.check is not None or data is not None:
        if data is None:
            data = read_lilim_data(args.check)
        check = check_solution(data, routes)
        for line in check.errors:
            print(f"  {line}")
        verdict = "feasible" if check.is_feasible else f"INFEASIBLE ({len(check.errors)} errors)"
        print(
            f"checked against {data.name}: {verdict}, {check.num_vehicles} vehicles, "
            f"distance {check.distance:.2f}"
        )
        return 0 if check.is_feasible else 1
    return 0


def cmd_check_lilim(args: argparse.Namespace) -> int:
    """``mrta check lilim FILE.txt X.sol``: the checker on a SINTEF solution file."""
    from mrta.lilim import check_solution, read_lilim_data, read_sol

    data = read_lilim_data(args.instance)
    check = check_solution(data, read_sol(args.solution))
    for line in check.errors:
        print(f"  {line}")
    verdict = "feasible" if check.is_feasible else f"INFEASIBLE ({len(check.errors)} errors)"
    print(f"{data.name}: {verdict}, {check.num_vehicles} vehicles, distance {check.distance:.2f}")
    return 0 if check.is_feasible else 1


def register_import(sub: Any) -> None:
    """Add ``mrta import lilim`` and ``mrta check lilim`` to the ``mrta`` subcommands."""
    p = sub.add_parser("import", help="convert a benchmark instance (Li & Lim) to instance JSON")
    kinds = p.add_subparsers(dest="import_kind", required=True, parser_class=type(p))
    q = kinds.add_parser(
        "lilim",
        help="a Li & Lim PDPTW file (.txt) to instance JSON",
        description="Convert a Li & Lim pickup-and-delivery file: K robots of capacity Q at the "
        "depot, one task per pickup-delivery pair (id t<pickup node>), windows, service times, "
        "shift until the depot's latest time; the node ids are kept for mrta export lilim.",
    )
    q.add_argument("file", help="Li & Lim instance file (e.g. lc101.txt)")
    q.add_argument("--out", required=True, metavar="INST.json", help="instance JSON to write")
    q.set_defaults(func=cmd_import_lilim)

    p = sub.add_parser("check", help="check a benchmark solution file (Li & Lim .sol)")
    kinds = p.add_subparsers(dest="check_kind", required=True, parser_class=type(p))
    q = kinds.add_parser(
        "lilim",
        help="check SINTEF .sol routes against a Li & Lim instance",
        description="Check every rule independently of mrta's planner: each node once, pickup "
        "before delivery on one route, capacity, windows, back at the depot in time, at most K "
        "routes. Exit code 1 if the solution is infeasible.",
    )
    q.add_argument("instance", help="Li & Lim instance file (.txt)")
    q.add_argument("solution", help="SINTEF solution file (.sol)")
    q.set_defaults(func=cmd_check_lilim)


def register_export(kinds: Any) -> None:
    """Add ``lilim`` to the kinds of ``mrta export``."""
    q = kinds.add_parser(
        "lilim",
        help="SINTEF .sol routes of a plan of a Li & Lim instance (original node ids)",
        description="Write a plan of a Li & Lim instance in SINTEF's .sol route format (node ids "
        "of the original file, depot left out) and check it with the independent checker when "
        "the Li & Lim file is known (the .txt instance, or --check). Exit code 1 if the check "
        "finds the routes infeasible.",
    )
    q.add_argument("instance", help="Li & Lim file (.txt) or the JSON of mrta import lilim")
    q.add_argument("plan", help="plan JSON file (from mrta solve --out)")
    q.add_argument("--out", required=True, metavar="X.sol", help="solution file to write")
    q.add_argument(
        "--check",
        metavar="FILE.txt",
        default=None,
        help="Li & Lim file to check the routes against (when the instance is JSON)",
    )
    q.set_defaults(func=cmd_export_lilim)


def cmd_bench_lilim(args: argparse.Namespace) -> int:
    """``mrta bench lilim DIR``: see the module docstring."""
    from mrta.bench.lilim import (
        OBJECTIVE,
        SolveFn,
        find_instances,
        mrta_solver,
        read_bks,
        run_bench,
        summary_table,
        write_outputs,
    )
    from mrta.bench.peers_pdptw import PEERS
    from mrta.io import check_writable_folder
    from mrta.solvers import SOLVERS

    out = check_writable_folder(args.out, "--out")
    files = find_instances(args.folder, args.instances)
    bks_path = Path(args.bks) if args.bks else Path(args.folder) / "bks.csv"
    bks = read_bks(bks_path) if bks_path.is_file() else {}
    if args.bks and not bks_path.is_file():
        raise InputError(f"--bks {args.bks!r} is not a file")
    solvers: dict[str, SolveFn] = {}
    for name in args.solvers:
        if name not in SOLVERS:
            raise InputError(f"unknown solver {name!r}; choose from {', '.join(SOLVERS)}")
        solvers[name] = mrta_solver(name)
    if args.peers:
        solvers.update(PEERS)
    if not solvers:
        raise InputError("no solver to run: give --solvers or --peers")
    rows = run_bench(files, solvers, args.time_limit, bks, seed=args.seed, out=Path(out))
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else math.nan
    header = (
        f"{len(files)} instances from {args.folder}, time limit {args.time_limit:g} s per solve, "
        f"objective {OBJECTIVE}, seed {args.seed}; load average {load:.2f} at the end"
        + (" (loaded machine)" if load > 2 else "")
        + f"; best known from {bks_path if bks else '(none)'}."
    )
    write_outputs(Path(out), rows, list(solvers), header)
    print(summary_table(rows, list(solvers)))
    print(f"results.csv, summary.md, gap_by_class.png and solutions/ written to {out}")
    return 0


def register_bench(sub: Any) -> None:
    """Add ``mrta bench lilim`` to the ``mrta bench`` subcommands."""
    p = sub.add_parser(
        "lilim",
        help="the Li & Lim PDPTW benchmark: vehicles, distance and gap to the best known",
        description=(
            "Solve every Li & Lim file (*.txt) of DIR with each solver (objective "
            "robots,distance) and, with --peers, with PyVRP and OR-Tools at the same time "
            "limit; check every plan with the independent checker and score it against "
            "DIR/bks.csv. Writes results.csv, summary.md, gap_by_class.png and the .sol files."
        ),
    )
    p.add_argument("folder", metavar="DIR", help="folder of Li & Lim instance files")
    p.add_argument(
        "--time-limit",
        type=positive_float,
        default=30.0,
        metavar="S",
        help="seconds per solve, the same for every solver (default 30)",
    )
    p.add_argument(
        "--solvers",
        type=lambda text: [s.strip() for s in text.split(",") if s.strip()],
        default=["aco"],
        metavar="A,B",
        help="mrta solvers (default aco; an empty string for peers only)",
    )
    p.add_argument("--peers", action="store_true", help="also run PyVRP 0.14 and OR-Tools")
    p.add_argument(
        "--instances", metavar="GLOB", default=None, help="only files matching, e.g. 'lc1*'"
    )
    p.add_argument(
        "--bks", metavar="CSV", default=None, help="best-known file (default DIR/bks.csv)"
    )
    p.add_argument("--seed", type=non_negative_int, default=0, help="random seed (default 0)")
    p.add_argument("--out", metavar="DIR", default="bench-lilim", help="output folder")
    p.set_defaults(func=cmd_bench_lilim)
