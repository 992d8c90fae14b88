"""The ``lpjax`` command line.

::

    lpjax run CONFIG.yaml [key=value ...] [--output-dir DIR] [--t-end T]
                          [--restart SNAP.h5] [--no-progress]
    lpjax run --restart SNAP.h5 [key=value ...]     # the case stored in the snapshot
    lpjax verify NAME [--output-dir DIR] [--quick] [--shock-volume RATIO]
                      [--pair-radius min|max|C]
    lpjax calibrate CONFIG.yaml --data MEASUREMENTS.csv [--params gruneisen,c0]
                    [--start NAME=V,...] [--bounds NAME=LO:HI,...] [--holdout 0,3]
                    [--iterations N] [--method gauss-newton|adam] [key=value ...]
    lpjax tradeoff CASE|all [--quick] [--output-dir DIR]
    lpjax stability [CASE ...] [--quick] [--output-dir DIR]
    lpjax list

CONFIG is a path, or the name of a case in ``configs/`` (``lpjax run sod``). Overrides
are ``dotted.key=value`` with the value read as YAML (``scene.n=800``,
``scene.left=[1,0,1]``); flags win over overrides. Bad input and solver breakdowns print
``lpjax: error: <message>`` to stderr and exit with status 2.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import __version__

__all__ = ["main", "build_parser"]

EXIT_ERROR = 2


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="lpjax", description="Lagrangian particle solver for compressible flow (JAX).")
    parser.add_argument("--version", action="version", version=f"lpjax {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("run", help="run a case file", description=(
        "Run a case: a 1D case or a 2D scene (powder trough, mercury thimble, mercury jet). "
        "Writes config.yaml, HDF5 snapshots with an XDMF series, plots (1D: profiles.png; 2D: "
        "frames and the headline's history) and summary.json to a new run directory; the last "
        "stdout line is a JSON summary."))
    p.add_argument("config", nargs="?", metavar="CONFIG",
                   help="case file, or the name of a case in configs/ (see 'lpjax list'); "
                        "optional with --restart (the snapshot's case is used)")
    p.add_argument("overrides", nargs="*", metavar="key=value",
                   help="config overrides, e.g. scene.n=800 numerics.cfl=0.4")
    p.add_argument("--output-dir", metavar="DIR", help="parent of the run directory "
                   "(output.dir)")
    p.add_argument("--t-end", type=float, metavar="T", help="final time (scene.t_end)")
    p.add_argument("--restart", metavar="SNAP.h5", help="continue from this snapshot")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser("verify", help="run a verification case",
                       description="Run one verification case of lpjax.verify.")
    p.add_argument("name", metavar="NAME", help="verification case")
    p.add_argument("--output-dir", metavar="DIR", default="runs/verify",
                   help="where its outputs go (default: runs/verify)")
    p.add_argument("--quick", action="store_true", help="a smaller, faster version")
    p.add_argument("--shock-volume", type=float, metavar="RATIO",
                   help="2D/3D cases (noh, sedov, sedov-3d, sod-2d, yee, gresho, vacuum-disk, vacuum-ball): project the volume "
                        "onto the particle configuration at pairs across a pressure ratio above RATIO "
                        "(opt-in, lpjax.shock_volume; 3 is the value measured)")
    p.add_argument("--pair-radius", type=_pair_radius_arg, metavar="min|max|C",
                   help="2D/3D cases as --shock-volume: a pair within the smaller (min) or the larger "
                        "(max) of the two particles' search radii, or the larger capped at C >= 1 times "
                        "the smaller (default 2, lpjax.pairs.pair_radius)")
    p.set_defaults(func=_cmd_verify)

    p = sub.add_parser("calibrate", help="fit coefficients to measured splash velocities",
                       description=(
        "Fit closure/EOS coefficients of a powder-trough scene to measured splash "
        "velocities by gradient-based least squares through differentiable runs "
        "(lpjax.calibrate, docs/calibration.md). Writes fit.json, loss.png and "
        "predicted_vs_measured.png; the last stdout line is the fit as JSON."))
    p.add_argument("config", metavar="CONFIG", help="scene file or name in configs/")
    p.add_argument("overrides", nargs="*", metavar="key=value", help="scene overrides")
    p.add_argument("--data", required=True, metavar="CSV", help="measurements (one experiment a "
                   "row: protons_per_pulse, splash_velocity, uncertainty[, lift_height, lift_uncertainty])")
    p.add_argument("--params", default="gruneisen", help="comma-separated coefficients to fit "
                   "(gamma, n, c0, gruneisen; default: gruneisen)")
    p.add_argument("--start", default="", metavar="NAME=V,...", help="starting values")
    p.add_argument("--bounds", default="", metavar="NAME=LO:HI,...", help="bounds (either may be empty)")
    p.add_argument("--holdout", default="", metavar="ROWS", help="comma-separated rows (from 0) left "
                   "out of the fit; their prediction error is reported")
    p.add_argument("--iterations", type=int, default=20, help="optimiser steps at most (default 20)")
    p.add_argument("--method", default="gauss-newton", choices=("gauss-newton", "adam"))
    p.add_argument("--learning-rate", type=float, default=0.05, help="adam's step (default 0.05)")
    p.add_argument("--rows", default="sequential", choices=("sequential", "vmap"),
                   help="run the rows one after another (default; as fast on a CPU, less memory) "
                   "or as one vmapped batch (for an accelerator)")
    p.add_argument("--output-dir", default="runs/calibrate", metavar="DIR",
                   help="where the outputs go (default: runs/calibrate)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_calibrate)

    p = sub.add_parser("tradeoff", help="speed/accuracy trade study of a case",
                       description=(
        "Sweep method, particle count, CFL, precision and SPH neighbour count on one case "
        "(lpjax.tradeoff, docs/tradeoff.md): error against wall time. Writes CASE.json, "
        "CASE.png (Pareto plot) and CASE.md (cheapest setting per method for target errors); "
        "the last stdout line is a JSON summary."))
    p.add_argument("case", metavar="CASE", help="smooth-wave, sod, gresho, sedov, powder or all")
    p.add_argument("--quick", action="store_true", help="the small study (a few minutes a case)")
    p.add_argument("--output-dir", metavar="DIR", default="runs/tradeoff",
                   help="where the outputs go (default: runs/tradeoff)")
    p.set_defaults(func=_cmd_tradeoff)

    p = sub.add_parser("stability", help="stability at the extremes: each case's outcome and error",
                       description=(
        "Run the extreme cases (lpjax.stability, docs/stability.md) with each of their methods and "
        "classify every run: ok (within the stated error), inaccurate, stopped (with the step, time "
        "and particle), refused, or nan / error (a defect). Writes stability.json and stability.md; "
        "exits with status 1 when a run returned NaN or raised an unexpected error."))
    p.add_argument("cases", metavar="CASE", nargs="*", help="case names (default: all)")
    p.add_argument("--quick", action="store_true", help="the quick resolutions")
    p.add_argument("--output-dir", metavar="DIR", default="runs/stability",
                   help="where the outputs go (default: runs/stability)")
    p.set_defaults(func=_cmd_stability)

    p = sub.add_parser("list", help="list the case files in configs/")
    p.set_defaults(func=_cmd_list)
    return parser


# ----------------------------------------------------------------------------- commands
def _cmd_run(args) -> int:
    from . import scene1d
    from .io import read_snapshot

    config, overrides = args.config, list(args.overrides)
    if config is not None and "=" in config and not Path(config).exists():
        overrides.insert(0, config)  # `lpjax run --restart S key=value`: no CONFIG given
        config = None
    settings = {}
    if args.output_dir is not None:
        settings["output.dir"] = args.output_dir
    if args.t_end is not None:
        settings["scene.t_end"] = args.t_end
    if args.no_progress:
        settings["output.progress"] = False
    if config is not None:
        from . import scene_nd
        from .config import load_config

        path = scene1d.find_config(config)
        if scene_nd.is_scene_nd(load_config(path, overrides)):  # a 2D scene
            if args.restart is not None:
                raise ValueError("--restart is implemented for 1D cases only")
            scene_nd.run_case(scene_nd.load_case(path, overrides, settings))
            return 0
        cfg = scene1d.load_case(path, overrides, settings)
    elif args.restart is not None:
        from .config import apply_overrides, set_by_dotted

        try:
            stored = read_snapshot(args.restart).config
        except OSError as exc:
            if isinstance(exc, FileNotFoundError):
                raise
            raise ValueError(str(exc)) from exc
        if not stored:
            raise ValueError(f"snapshot {args.restart} stores no case config; name CONFIG")
        stored.get("output", {})["name"] = None  # a new run directory, never the old one
        cfg = apply_overrides(stored, overrides)
        for key, value in settings.items():
            set_by_dotted(cfg, key, value)
        cfg = scene1d.resolve(cfg)
    else:
        raise ValueError("'lpjax run' needs a CONFIG (a case file or a name from "
                         "'lpjax list'), or --restart SNAP.h5")
    scene1d.run_case(cfg, restart=args.restart)
    return 0


def _pair_radius_arg(text: str):
    """--pair-radius: "min", "max" or a cap C >= 1 (lpjax.pairs.pair_cap)."""
    from .pairs import check_pair_radius
    try:  # float("mean") and a cap below 1 both fail here
        return check_pair_radius(text if text in ("min", "max") else float(text))
    except ValueError as e:
        raise argparse.ArgumentTypeError(f"must be 'min', 'max' or a number C >= 1; got {text!r}") from e


def _cmd_verify(args) -> int:
    try:
        from . import verify
    except ImportError as exc:
        raise ValueError(f"verification cases are not available: {exc}") from exc
    names = list(getattr(verify, "CASES", {}))
    if args.name not in names:
        raise ValueError(f"unknown verification case {args.name!r}; valid: "
                         f"{', '.join(names) or '(none)'}")
    options = {k: v for k, v in (("shock_volume", args.shock_volume), ("pair_radius", args.pair_radius))
               if v is not None}
    out = verify.run_case(args.name, output_dir=args.output_dir, quick=args.quick, options=options)
    if isinstance(out, dict) and out.get("passed") is False:
        return 1
    return 0


def _cmd_tradeoff(args) -> int:
    from . import tradeoff

    if args.case != "all":
        tradeoff.get_case(args.case)  # ValueError naming the valid cases
    tradeoff.run_case(args.case, quick=args.quick, output_dir=args.output_dir)
    return 0


def _cmd_stability(args) -> int:
    from . import stability

    unknown = [c for c in args.cases if c not in stability.CASES]
    if unknown:
        raise ValueError(f"unknown stability case(s) {', '.join(unknown)}; valid: {', '.join(stability.CASES)}")
    rows = stability.run_all(quick=args.quick, cases=args.cases or None, echo=True)
    paths = stability.write_outputs(rows, args.output_dir)
    print(f"wrote {paths['md']} and {paths['json']}")
    return 1 if any(r["outcome"] in ("nan", "error") for r in rows) else 0


def _pairs(text: str, what: str) -> dict:
    out = {}
    for item in filter(None, (t.strip() for t in text.split(","))):
        if "=" not in item:
            raise ValueError(f"{what}: expected NAME=VALUE, got {item!r}")
        k, v = (t.strip() for t in item.split("=", 1))
        out[k] = v
    return out


def _cmd_calibrate(args) -> int:
    import json

    from . import calibrate, scene_nd
    from .config import load_config
    from .scene1d import find_config

    path = find_config(args.config)
    if not scene_nd.is_scene_nd(load_config(path, args.overrides)):
        raise ValueError(f"{path}: calibration needs a powder-trough scene (scene.kind)")
    data = calibrate.read_measurements(args.data)
    names = [n.strip() for n in args.params.split(",") if n.strip()]

    def num(k, v):
        try:
            return float(v)
        except ValueError:
            raise ValueError(f"{k}: {v!r} is not a number") from None

    start = {k: num(f"--start {k}", v) for k, v in _pairs(args.start, "--start").items()}
    bounds = {}
    for k, v in _pairs(args.bounds, "--bounds").items():
        if ":" not in v:
            raise ValueError(f"--bounds {k}: expected LO:HI (either may be empty), got {v!r}")
        lo, hi = v.split(":", 1)
        bounds[k] = (num(f"--bounds {k}", lo) if lo.strip() else None,
                     num(f"--bounds {k}", hi) if hi.strip() else None)
    try:
        holdout = [int(t) for t in args.holdout.split(",") if t.strip()]
    except ValueError:
        raise ValueError(f"--holdout: expected comma-separated row numbers, got {args.holdout!r}") from None
    model = calibrate.SplashModel(scene_nd.load_case(path, args.overrides))
    res = calibrate.fit(model, data, names, start=start, bounds=bounds, iterations=args.iterations,
                        method=args.method, learning_rate=args.learning_rate, holdout=holdout,
                        progress=not args.no_progress, rows=args.rows)
    summ = calibrate.write_outputs(res, args.output_dir)
    for k in res.names:
        s = res.sigma[k]
        print(f"{k:>10} = {res.theta[k]:.6g} +- {s:.3g}  (start {res.theta_start[k]:.6g})")
    print(f"chi2 = {res.chi2:.4g} for {res.dof} degrees of freedom; {res.iterations} iterations, "
          f"{res.evaluations} runs with gradients, {res.wall_time:.1f} s; outputs in {args.output_dir}")
    print(json.dumps({k: summ[k] for k in ("fitted", "sigma", "correlation", "chi2", "dof",
                                            "iterations", "holdout_error")}))
    return 0


def _describe(path: Path) -> tuple[str, str]:
    """(kind, first comment line) of a case file, for 'lpjax list'."""
    from .config import load_config

    desc = ""
    for line in path.read_text().splitlines():
        if line.startswith("#"):
            desc = line.lstrip("#").strip()
            break
        if line.strip():
            break
    try:
        kind = load_config(path).get("scene", {}).get("kind", "-") or "-"
    except Exception:  # noqa: BLE001 - a broken file still gets listed
        kind = "?"
    return str(kind), desc


def _cmd_list(args) -> int:
    from . import scene1d

    paths = scene1d.list_configs()
    if not paths:
        print(f"no case files in {scene1d.CONFIG_DIR}")
        return 0
    rows = [(p.name, *_describe(p)) for p in paths]
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows)
    print(f"case files in {scene1d.CONFIG_DIR}:")
    for name, kind, desc in rows:
        print(f"  {name:<{w0}}  {kind:<{w1}}  {desc}".rstrip())
    return 0


# ----------------------------------------------------------------------------- main
def main(argv=None) -> int:
    """Run the command line; returns the exit status (0 ok, 2 bad input or breakdown)."""
    from .config import ConfigError
    from .errors import LPError

    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if args.command in ("run", "calibrate"):  # overrides may also follow the flags: argparse leaves those
        args.overrides += [e for e in extra if "=" in e and not e.startswith("-")]
        extra = [e for e in extra if not ("=" in e and not e.startswith("-"))]
    if extra:
        parser.error(f"unrecognized arguments: {' '.join(extra)}")
    try:
        return args.func(args)
    except (ConfigError, ValueError, FileNotFoundError, LPError) as exc:
        print(f"lpjax: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        print("lpjax: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
