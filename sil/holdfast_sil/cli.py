"""``holdfast-sil``: run scenarios, write the report, sweep, benchmark.

    holdfast-sil list
    holdfast-sil run SCENARIO --out DIR [--set KEY=VALUE ...] [--variant double|float] [--record PATH]
                                        [--transport KIND] [--gcs CONNECTION] [--nav-protocol mavlink|nmea]
                                        [--plots]
    holdfast-sil report [--out build/report] [--jobs N] [--no-convergence]
    holdfast-sil seagoing [--out build/seagoing] [--jobs N] [--set KEY=VALUE ...]
    holdfast-sil sweep [--out build/sweep] [--jobs N] [--scheme NAME ...] [--az DEG_S ...] [--df KN_S ...]
    holdfast-sil bench [--scenario case2-ftc-ado-ads] [--repeat 5] [--set KEY=VALUE ...]
    holdfast-sil coeffs [--check]
    holdfast-sil capability [--out build/capability] [--scheduler ADDRESS] [--workers N] [--step-deg 10]
                            [--failures all|none|1,2] [--duration S] [--warmup S] [--pos-limit M] [--psi-limit DEG]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

from . import link as linkmod


def _parse_sets(items: list[str]) -> dict[str, object]:
    from .scenario import ScenarioError, parse_value
    out: dict[str, object] = {}
    for it in items:
        if "=" not in it:
            raise ScenarioError(f"--set {it!r}: expected KEY=VALUE")
        k, v = it.split("=", 1)
        out[k.strip()] = parse_value(v.strip())
    return out


def cmd_list(_: argparse.Namespace) -> int:
    from .scenario import SCENARIO_DIR, load_scenario
    for p in sorted(SCENARIO_DIR.glob("*.toml")):
        s = load_scenario(p.stem)
        print(f"{p.stem:24s} {s.title}")
    return 0


def cmd_run(a: argparse.Namespace) -> int:
    from . import plots, runner, sim
    from .scenario import load_scenario
    scn = load_scenario(a.scenario, _parse_sets(a.set))
    link = None
    if linkmod.TRANSPORTS[a.transport].wire or a.gcs or a.no_operator:
        from .transport.runopts import open_link  # the wire transports (docs/transports.md)
        link = open_link(a.transport, scn, a.variant, a.gcs, operator=not a.no_operator,
                         nav_protocol=a.nav_protocol)
    elif a.nav_protocol != "mavlink":
        raise SystemExit(f"--nav-protocol {a.nav_protocol} needs the node on a wire (--transport virtual or vcan)")
    try:
        res = sim.run(scn, link=link, variant=a.variant, progress=not a.no_progress and sys.stderr.isatty(),
                      record=Path(a.record) if a.record else None, transport=a.transport)
    finally:
        if link is not None:
            link.close()
    out = Path(a.out)
    m = runner.save_run(res, out)
    if a.plots:
        plots.make_all(out / "figures", {scn.name: res})
    print(json.dumps({k: m[k] for k in ("settle_time_s", "iae", "itse", "control_index", "steady_max_abs_err")}))
    print(f"{scn.name}: {scn.duration_s:g} s simulated in {res.wall_s:.2f} s; wrote {out / 'metrics.json'}")
    return 0


def cmd_report(a: argparse.Namespace) -> int:
    from .report import write_report
    p = write_report(Path(a.out), n_jobs=a.jobs, with_convergence=not a.no_convergence)
    print(f"wrote {p}")
    return 0


def cmd_seagoing(a: argparse.Namespace) -> int:
    from .report import write_seagoing
    p = write_seagoing(Path(a.out), n_jobs=a.jobs, overrides=_parse_sets(a.set))
    print(f"wrote {p}")
    return 0


def cmd_sweep(a: argparse.Namespace) -> int:
    from .sweep import AZ_RATES_DEG_S, SCHEMES, THRUST_RATES_KN_S, run_sweep
    rows = run_sweep(Path(a.out), tuple(a.scheme) if a.scheme else SCHEMES, n_jobs=a.jobs,
                     az=tuple(a.az) if a.az else AZ_RATES_DEG_S, df=tuple(a.df) if a.df else THRUST_RATES_KN_S)
    print((Path(a.out) / "sweep.md").read_text())
    print(f"{len(rows)} runs; wrote {Path(a.out) / 'sweep.md'}")
    return 0


def cmd_bench(a: argparse.Namespace) -> int:
    from . import sim
    from .scenario import load_scenario
    scn = load_scenario(a.scenario, _parse_sets(a.set))
    sim.run(scn, variant=a.variant)  # warm-up (imports, page cache)
    from .plant import available
    walls = []
    cpus = []
    loops = []
    for _ in range(a.repeat):
        t0 = time.perf_counter()
        c0 = time.process_time()
        r = sim.run(scn, variant=a.variant)
        cpus.append(time.process_time() - c0)
        walls.append(time.perf_counter() - t0)
        loops.append(r.wall_s)
    med = statistics.median(walls)
    print(f"bench: {scn.name}, {scn.duration_s:g} s simulated, control {1 / scn.dt_s:g} Hz, physics "
          f"{scn.physics_hz:g} Hz, in-process ({a.variant}), plant in {'C' if available() else 'Python'}, "
          f"{a.repeat} runs")
    print("  wall per run (s): " + ", ".join(f"{w:.3f}" for w in walls))
    print("  CPU per run (s):  " + ", ".join(f"{c:.3f}" for c in cpus))
    print(f"  median {med:.3f} s wall, {statistics.median(cpus):.3f} s CPU (loop incl. environment set-up "
          f"{statistics.median(loops):.3f} s wall) -> {scn.duration_s / med:.0f}x faster than real time "
          "(goal >= 100x; a 500 s run < 0.25 s on one core)")
    return 0


def cmd_vessel(a: argparse.Namespace) -> int:
    from .vessel_report import BASES, write_vessel
    if a.vessel not in BASES:
        print(f"vessel: no report scenarios for {a.vessel!r} (known: {', '.join(sorted(BASES))})")
        return 2
    path = write_vessel(a.vessel, Path(a.out or f"build/vessel-{a.vessel}"), a.jobs)
    print(f"wrote {path}")
    return 0


def cmd_coeffs(a: argparse.Namespace) -> int:
    from . import vessels
    try:
        info = vessels.load_info(a.vessel)
    except vessels.VesselError as exc:
        print(f"coeffs: {exc}")
        return 2
    if a.check:
        bad = vessels.check_data(info)
        if bad:
            print(f"coefficient files of {info.name} differ from their models: " + ", ".join(bad))
            return 1
        print(f"coefficient files of {info.name} match their models")
        return 0
    for p in vessels.write_data(info):
        print(f"wrote {p}")
    return 0


def cmd_capability(a: argparse.Namespace) -> int:
    from .capability import CapabilityError, Settings, run_capability
    try:
        if a.directions:
            dirs = [float(x) for x in a.directions.split(",")]
        else:
            if not 0.0 < a.step_deg <= 360.0:
                raise CapabilityError("--step-deg must be in (0, 360]")
            n = int(round(360.0 / a.step_deg))
            dirs = [i * a.step_deg for i in range(n)]
        if a.failures == "all":
            fails = None
        elif a.failures == "none":
            fails = []
        else:
            fails = [int(x) - 1 for x in a.failures.split(",")]
            if any(f < 0 for f in fails):
                raise CapabilityError("--failures: thruster numbers start at 1")
    except ValueError as exc:
        print(f"holdfast-sil: error: {exc}", file=sys.stderr)
        return 2
    st = Settings(scenario=a.scenario, directions_deg=dirs, failures=fails, duration_s=a.duration,
                  warmup_s=a.warmup, pos_limit_m=a.pos_limit, psi_limit_deg=a.psi_limit, seed=a.seed,
                  wind_offset_deg=a.wind_offset, wave_offset_deg=a.wave_offset,
                  current_offset_deg=a.current_offset, variant=a.variant,
                  env_table=str(Path(a.env_table).resolve()) if a.env_table else Settings().env_table)
    out = Path(a.out)
    try:
        summ = run_capability(out, st, scheduler=a.scheduler, n_workers=a.workers,
                              cache_dir=None if a.no_cache else Path(a.cache or out / "cache"),
                              with_qs=not a.no_quasi_static, progress=not a.no_progress, inline=a.inline)
    except CapabilityError as exc:
        print(f"holdfast-sil: error: {exc}", file=sys.stderr)
        return 2
    print((out / "capability.md").read_text())
    print(f"capability number intact {summ['capability_number_intact']:g}, DP2 {summ['capability_number_dp2']:g}; "
          f"wrote {out / 'capability.md'}, capability-rose.png, capability_runs.csv/.parquet")
    return 0


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="holdfast-sil", description="holdfast software-in-the-loop harness")
    sub = ap.add_subparsers(dest="cmd", required=True)
    sub.add_parser("list", help="list the scenarios").set_defaults(fn=cmd_list)
    r = sub.add_parser("run", help="run one scenario, write DIR/metrics.json and DIR/timeseries.npz")
    r.add_argument("scenario", help="name in scenarios/ or a path to a .toml file")
    r.add_argument("--out", required=True, help="output directory")
    r.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key (dotted, TOML value), e.g. thrusters.dalpha_max_deg_s=20")
    r.add_argument("--variant", choices=sorted(linkmod.VARIANTS), default="double",
                   help="controller arithmetic: double (host reference) or float (target)")
    r.add_argument("--record", metavar="PATH", help="record every step's inputs/outputs for replay")
    r.add_argument("--transport", default="inproc", choices=list(linkmod.TRANSPORTS),
                   help="controller link: " + "; ".join(f"{k}: {t.summary}" for k, t in linkmod.TRANSPORTS.items())
                        + " (docs/transports.md)")
    r.add_argument("--gcs", metavar="CONNECTION",
                   help="also send the node's MAVLink to a ground station, e.g. udpout:127.0.0.1:14550 "
                        "(a wire transport; lockstep runs are then paced to real time)")
    r.add_argument("--nav-protocol", choices=["mavlink", "nmea"], default="mavlink",
                   help="how the nav sensors talk to the node over a wire: MAVLink GLOBAL_POSITION_INT + ATTITUDE, "
                        "or NMEA 0183 GGA + HDT (virtual, vcan: lines of their own; vcan-daemon: UDP datagrams to "
                        "holdfastd's --nmea-udp port)")
    r.add_argument("--no-operator", action="store_true",
                   help="the built-in operator (MAVLink system 245) never engages DP: a ground station does; "
                        "without it the operator engages at the start and hands over as soon as a GCS speaks")
    r.add_argument("--plots", action="store_true", help="also write the figures this run supports")
    r.add_argument("--no-progress", action="store_true")
    r.set_defaults(fn=cmd_run)
    p = sub.add_parser("report", help="run the paper's experiments and write figures + report.md")
    p.add_argument("--out", default="build/report")
    p.add_argument("--jobs", type=int, default=0, help="worker processes (0: all cores)")
    p.add_argument("--no-convergence", action="store_true", help="skip the step-size study")
    p.set_defaults(fn=cmd_report)
    g = sub.add_parser("seagoing", help="the at-sea section alone: ideal / raw-fed / estimator per seagoing scenario")
    g.add_argument("--out", default="build/seagoing")
    g.add_argument("--jobs", type=int, default=0)
    g.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override applied to every run, e.g. duration_s=100")
    g.set_defaults(fn=cmd_seagoing)
    s = sub.add_parser("sweep", help="Case 2 sensitivity to thruster rate limits and initial azimuth")
    s.add_argument("--out", default="build/sweep")
    s.add_argument("--jobs", type=int, default=0)
    s.add_argument("--scheme", action="append", help="scenario name (repeatable); default: sweep.SCHEMES")
    s.add_argument("--az", type=float, action="append", help="azimuth rate, deg/s (repeatable); default: all")
    s.add_argument("--df", type=float, action="append", help="thrust rate, kN/s (repeatable); default: all")
    s.set_defaults(fn=cmd_sweep)
    b = sub.add_parser("bench", help="wall time of one in-process run, median of several (printed)")
    b.add_argument("--scenario", default="case2-ftc-ado-ads")
    b.add_argument("--repeat", type=int, default=5)
    b.add_argument("--variant", choices=sorted(linkmod.VARIANTS), default="double")
    b.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key, e.g. sea.trig=\"table\" (docs/capability.md)")
    b.set_defaults(fn=cmd_bench)
    v = sub.add_parser("vessel", help="a vessel's report section: its scenarios intact and with each single "
                       "thruster failure")
    v.add_argument("vessel", help="vessel name (config/vessels/NAME.toml)")
    v.add_argument("--out", default=None, help="output directory (default build/vessel-NAME)")
    v.add_argument("--jobs", type=int, default=0)
    v.set_defaults(fn=cmd_vessel)
    c = sub.add_parser("coeffs", help="regenerate (or --check) the shipped coefficient data files")
    c.add_argument("--check", action="store_true")
    c.add_argument("--vessel", default="paper", help="vessel name (config/vessels/NAME.toml) or vessel file")
    c.set_defaults(fn=cmd_coeffs)
    k = sub.add_parser("capability", help="DP capability rose (time domain on Dask, and quasi-static)")
    k.add_argument("--out", default="build/capability")
    k.add_argument("--scenario", default="case2-ftc-ado-ads-kchi-half",
                   help="controller/vessel of the runs (default: holdfast's shipped configuration, D-ADS-3)")
    k.add_argument("--scheduler", default="local",
                   help="'local' (a LocalCluster of this machine's cores) or a Dask scheduler address")
    k.add_argument("--workers", type=int, default=0, help="LocalCluster worker processes (0: all cores)")
    k.add_argument("--inline", action="store_true", help="run every cell in this process (no Dask)")
    k.add_argument("--step-deg", type=float, default=10.0, help="direction step, deg (default 10: 36 directions)")
    k.add_argument("--directions", help="explicit comma-separated directions, deg (overrides --step-deg)")
    k.add_argument("--failures", default="all", help="'all', 'none' or thruster numbers from 1, e.g. 1,3")
    k.add_argument("--duration", type=float, default=1200.0, help="run length, s")
    k.add_argument("--warmup", type=float, default=300.0, help="excluded start of each run, s")
    k.add_argument("--pos-limit", type=float, default=5.0, help="acceptance: radial excursion, m")
    k.add_argument("--psi-limit", type=float, default=3.0, help="acceptance: heading excursion, deg")
    k.add_argument("--seed", type=int, default=1)
    k.add_argument("--wind-offset", type=float, default=0.0, help="wind direction minus the rose's, deg")
    k.add_argument("--wave-offset", type=float, default=0.0)
    k.add_argument("--current-offset", type=float, default=0.0)
    k.add_argument("--env-table", help="environment table (TOML, as data/capability_env.toml)")
    k.add_argument("--variant", choices=sorted(linkmod.VARIANTS), default="double")
    k.add_argument("--cache", help="cell cache directory (default OUT/cache)")
    k.add_argument("--no-cache", action="store_true")
    k.add_argument("--no-quasi-static", action="store_true")
    k.add_argument("--no-progress", action="store_true")
    k.set_defaults(fn=cmd_capability)
    return ap


def main(argv: list[str] | None = None) -> int:
    from .config import ConfigError
    from .record import RecordingError
    from .scenario import ScenarioError
    args = build_parser().parse_args(argv)
    try:
        return int(args.fn(args))
    except (ScenarioError, ConfigError, RecordingError, linkmod.LinkError, RuntimeError) as exc:
        print(f"holdfast-sil: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
