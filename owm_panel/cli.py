"""The ``owm-panel`` command line: run a scenario, print windows, rebuild the sample data.

Parse → call the library → print or write; no physics here. A user error (an
:class:`~owm_panel.errors.OwmError`) ends with exit code 2 and its one-line reason, never a
traceback.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from .errors import OwmError

SAMPLE_DIR = Path(__file__).resolve().parent.parent / "sample_data"
DEFAULT_SCENARIO = SAMPLE_DIR / "horns_rev3_forecast.toml"


class _Progress:
    """tqdm bar shown only for work that lasts more than a second (the ``progress(done, total)``
    callback shared with the app)."""

    def __init__(self, desc, *, enabled=True):
        self.desc, self.enabled, self.bar, self.t0 = desc, enabled, None, time.perf_counter()

    def __call__(self, done, total):
        if not self.enabled:
            return
        if self.bar is None:
            if time.perf_counter() - self.t0 < 1.0 and done < total:
                return
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc=self.desc, leave=False, file=sys.stderr)
        self.bar.total = total
        self.bar.n = done
        self.bar.refresh()

    def close(self):
        if self.bar is not None:
            self.bar.close()


def _cmd_run(args):
    from . import windows
    from .scenario import Scenario

    sc = Scenario.from_toml(args.scenario)
    if args.engine:
        sc.engine = args.engine
    prog = _Progress("trips", enabled=not args.quiet)
    t0 = time.perf_counter()
    try:
        res = sc.run(progress=prog)
    finally:
        prog.close()
    elapsed = time.perf_counter() - t0
    table = windows.daily_table(res.trips)
    print(f"{sc.title}: {res.trips.sizes['trip']} trips, engine {sc.engine}, "
          f"{elapsed:.1f} s")
    print(table.to_string())
    if args.out:
        path = res.save(args.out)
        print(f"results written to {path}")
    return 0


def _cmd_windows(args):
    from . import windows
    from .scenario import load_results

    _, grid = load_results(args.results)
    if grid is None:
        raise OwmError(f"results file '{args.results}' has no window grid (group 'windows')")
    print(windows.format_grid(grid))
    return 0


def _cmd_sample_data(args):
    from . import samples

    paths = samples.build_sample_data(Path(args.out))
    for p in paths if isinstance(paths, list | tuple) else paths.values():
        print(p)
    return 0


def build_parser():
    p = argparse.ArgumentParser(prog="owm-panel", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("run", help="simulate a scenario and print the feasible departures")
    r.add_argument("scenario", help="scenario TOML file")
    r.add_argument("--out", help="write the results (NetCDF) here")
    r.add_argument("--engine", choices=["direct", "cached"], help="override the scenario's")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.set_defaults(func=_cmd_run)

    w = sub.add_parser("windows", help="print the Figure-10 window grid of a results file")
    w.add_argument("results", help="NetCDF written by 'owm-panel run --out'")
    w.set_defaults(func=_cmd_windows)

    s = sub.add_parser("sample-data", help="rebuild the shipped sample data")
    s.add_argument("--out", default=str(SAMPLE_DIR), help="folder (default: sample_data/)")
    s.set_defaults(func=_cmd_sample_data)

    return p


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except OwmError as exc:
        print(f"owm-panel: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("owm-panel: interrupted; no partial result was written", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
