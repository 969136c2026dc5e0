"""`mjx-biped bench`: MJX episode-steps/s at several batch sizes against native MuJoCo."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from mjx_biped.cli.common import out_folder
from mjx_biped.errors import BipedError


def _solver_pair(text: str) -> tuple[int, int]:
    try:
        k, ls = (int(v) for v in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected ITERATIONS:LS_ITERATIONS, e.g. 1:4, got {text!r}") from None
    return k, ls


def add_parser(subparsers, name: str) -> argparse.ArgumentParser:
    p = subparsers.add_parser(name, help="throughput of batched MJX episodes vs native MuJoCo",
                              description=__doc__)  # fmt: skip
    p.add_argument("--batch", type=int, nargs="+", default=[1000, 4096, 16384], help="episodes per rollout")
    p.add_argument("--duration", type=float, default=3.0, help="episode length, s (seed push at min(1, T/2) s)")
    p.add_argument("--native", action=argparse.BooleanOptionalAction, default=True, help="also time native MuJoCo")
    p.add_argument("--native-batch", type=int, nargs="+", default=[2048],
                   help="native batch size(s); the ratio uses the fastest (native is flat in B)")  # fmt: skip
    p.add_argument("--native-repeats", type=int, default=3, help="timed native runs per batch size")
    p.add_argument("--iterations", type=int, default=4, help="baseline solver iterations")
    p.add_argument("--ls-iterations", type=int, default=8, help="baseline line-search iterations")
    p.add_argument("--unroll", type=int, default=1, help="baseline lax.scan unroll of the time loop")
    p.add_argument("--repeats", type=int, default=5, help="timed runs per row (median reported)")
    p.add_argument("--scan-batch", type=int, default=0, help="batch of the lever rows (default: largest --batch)")
    p.add_argument("--scan-unroll", type=int, nargs="*", default=[], help="unroll values to try")
    p.add_argument("--scan-solver", type=_solver_pair, nargs="*", default=[], metavar="K:LS",
                   help="solver iterations:line-search iterations to try, e.g. 2:4 1:4")  # fmt: skip
    p.add_argument("--sweep", action=argparse.BooleanOptionalAction, default=True,
                   help="roll an impulse sweep per row to check what a lever does to falls")  # fmt: skip
    p.add_argument("--budget", type=float, default=0.0, help="seconds after which no new row starts (0: none)")
    p.add_argument(
        "--figures",
        nargs="+",
        default=None,
        metavar="NAME",
        help="instead of the lever table: the performance figures against their targets "
        "(all, or stand_run walk_run ga_vs_bare mcap_overhead native_16k batch_65k compile cpu_default)",
    )
    p.add_argument(
        "--generations",
        type=int,
        default=200,
        help="with --figures: generations of the seed-scale standing run (< 200: the rest projected)",
    )
    p.add_argument("--walk-generations", type=int, default=200, help="the same for the seed-scale walking run")
    p.add_argument("--out", type=Path, default=None,
                   help="write results as JSON here, rewritten after each row (its folder is created)")  # fmt: skip
    return p


def _write(path: Path, result: dict) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(result, indent=2, default=float) + "\n")
    os.replace(tmp, path)  # readers never see a half-written file


def run(args: argparse.Namespace) -> int:
    from mjx_biped.tools import bench  # lazily: discovering subcommands must not load jax

    if args.figures:
        return _figures(args)
    spec = bench.BenchSpec(
        batches=tuple(args.batch),
        duration=args.duration,
        unroll=args.unroll,
        iterations=args.iterations,
        ls_iterations=args.ls_iterations,
        repeats=args.repeats,
        native=args.native,
        native_batches=tuple(args.native_batch),
        native_repeats=args.native_repeats,
        scan_batch=args.scan_batch,
        scan_unroll=tuple(args.scan_unroll),
        scan_solver=tuple(args.scan_solver),
        sweep=args.sweep,
        budget_s=args.budget,
    )
    if args.out is not None:
        out_folder(args.out.parent)

    def on_row(row: dict, partial: dict) -> None:
        print(f"row: {json.dumps(row, default=float)}", file=sys.stderr, flush=True)
        if args.out is not None:  # a run killed later keeps the rows it finished
            _write(args.out, partial)

    result = bench.run(spec, on_row)
    if args.out is not None:
        _write(args.out, result)
    print(bench.table(result))
    return 0


def _figures(args: argparse.Namespace) -> int:
    from mjx_biped.tools import bench_figures

    names = list(bench_figures.FIGURES) if args.figures == ["all"] else args.figures
    spec = bench_figures.FigureSpec(generations=args.generations, walk_generations=args.walk_generations,
                                    repeats=min(args.repeats, 3))  # fmt: skip
    if args.out is not None:
        out_folder(args.out.parent)
        previous = json.loads(args.out.read_text()) if args.out.exists() else {}

    def on_figure(name: str, partial: dict) -> None:
        print(f"figure {name}: {json.dumps(partial['figures'][name], default=float)}", file=sys.stderr, flush=True)
        if args.out is not None:  # earlier figures of the file are kept unless measured again
            merged = {**partial, "figures": {**previous.get("figures", {}), **partial["figures"]}}
            _write(args.out, merged)

    result = bench_figures.run(names, spec, on_figure, command="mjx-biped " + " ".join(sys.argv[1:]))
    print(bench_figures.table(result))
    return 0


def main(argv: list[str] | None = None) -> int:
    """Run the bench alone, without discovering the other subcommands (what the GPU script calls)."""
    from mjx_biped.cli.main import Parser  # one-line argument errors, defaults in --help

    p = Parser(prog="python -m mjx_biped.cli.bench")
    args = add_parser(p.add_subparsers(dest="command", required=True), "bench").parse_args(argv)
    try:
        return run(args)
    except BipedError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
