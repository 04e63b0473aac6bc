"""Figures matching the paper's Figures 8-25 (plus the ADS state), one PNG per figure.

Each figure function takes the runs it needs (sim.Result by scenario name) and writes ``figNN-*.png``.
Units: positions m, heading deg, forces kN, yaw moment kN m (the paper's axes use the same quantities).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .metrics import errors_deg  # noqa: E402
from .sim import Result  # noqa: E402

AX3_POS = ("x (m)", "y (m)", "psi (deg)")
AX3_ERR = ("e_x (m)", "e_y (m)", "e_psi (deg)")
AX3_TAU = ("surge (kN)", "sway (kN)", "yaw (kN m)")
STYLES = ["-", "--", "-.", ":"]
COLORS = ["tab:red", "tab:blue", "tab:green", "tab:orange", "tab:purple", "k"]


def _pose(r: Result) -> np.ndarray:
    """x m, y m, psi deg."""
    return errors_deg(r.eta)


def _err(r: Result) -> np.ndarray:
    """e_x m, e_y m, e_psi deg (eq. 25, wrapped)."""
    return errors_deg(r.error())


def _ref(r: Result) -> list[float]:
    """The setpoint in the units of _pose."""
    x, y, psi = r.eta_d
    return [float(x), float(y), float(np.degrees(psi))]


def _deg_broken(a_rad: np.ndarray) -> np.ndarray:
    """Azimuth in deg with NaN where it wraps through +-180 (no vertical lines across the plot)."""
    d = np.degrees(np.asarray(a_rad, dtype=float))
    jump = np.abs(np.diff(d)) > 180.0
    d[1:][jump] = np.nan
    return d


def _kn(x: np.ndarray) -> np.ndarray:
    return x / 1.0e3


def three(path: Path, title: str, t: np.ndarray, series: Sequence[tuple[str, np.ndarray]], ylabels: Sequence[str],
          refs: Sequence[float] | None = None, xlim: tuple[float, float] | None = None,
          inset: tuple[float, float] | None = None) -> Path:
    """Three stacked axes (one per DOF) with several labelled series of shape (n, 3)."""
    fig, axes = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True)
    for i, ax in enumerate(axes):
        for j, (label, y) in enumerate(series):
            ax.plot(t, y[:, i], STYLES[j % len(STYLES)], color=COLORS[j % len(COLORS)], lw=1.1, label=label)
        if refs is not None:
            ax.axhline(refs[i], color="k", lw=0.8, ls=":", label="desired" if i == 0 else None)
        ax.set_ylabel(ylabels[i])
        ax.grid(True, alpha=0.3)
        if inset is not None:
            lo, hi = inset
            sel = (t >= lo) & (t <= hi)
            iax = ax.inset_axes((0.55, 0.45, 0.42, 0.48))
            for j, (_, y) in enumerate(series):
                iax.plot(t[sel], y[sel, i], STYLES[j % len(STYLES)], color=COLORS[j % len(COLORS)], lw=0.9)
            if refs is not None:
                iax.axhline(refs[i], color="k", lw=0.6, ls=":")
            iax.tick_params(labelsize=7)
            iax.ticklabel_format(axis="y", useOffset=False)
            iax.grid(True, alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=4, fontsize=8, bbox_to_anchor=(0.5, 0.955), frameon=False)
    axes[-1].set_xlabel("t (s)")
    if xlim:
        axes[-1].set_xlim(*xlim)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 0.93))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def thrusters_fig(path: Path, title: str, r: Result) -> Path:
    """Commanded and actual thrust and azimuth of every thruster."""
    n = r.f_act.shape[1]
    fig, axes = plt.subplots(n, 2, figsize=(10, 2.2 * n + 0.8), sharex=True)
    for i in range(n):
        a = axes[i, 0]
        a.plot(r.t, _kn(r.out["f_cmd_N"][:, i]), "--", color="tab:blue", lw=0.9, label="command")
        a.plot(r.t, _kn(r.f_act[:, i]), "-", color="tab:red", lw=1.1, label="actual")
        a.axhline(r.scenario.specs[i].f_max_N / 1e3, color="k", ls=":", lw=0.8)
        a.set_ylabel(f"f{i + 1} (kN)")
        a.grid(True, alpha=0.3)
        b = axes[i, 1]
        b.plot(r.t, _deg_broken(r.out["alpha_cmd_rad"][:, i]), "--", color="tab:blue", lw=0.9, label="command")
        b.plot(r.t, _deg_broken(r.alpha_act[:, i]), "-", color="tab:red", lw=1.1, label="actual")
        b.set_ylabel(f"alpha{i + 1} (deg)")
        b.set_ylim(-185, 185)
        b.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    axes[-1, 0].set_xlabel("t (s)")
    axes[-1, 1].set_xlabel("t (s)")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _lab(r: Result) -> str:
    c = r.scenario.ctrl_cfg
    law = c["law"]["kind"]
    obs = c["obs"]["kind"]
    ads = " + ADS" if int(c["ads"]["enable"]) and law == "FTC" else ""
    return f"{law}" + (f" with {obs}" if obs != "NONE" else "") + ads


FigFn = Callable[[Path, dict[str, Result]], list[Path]]


def make_all(outdir: Path, runs: dict[str, Result], prefix: str = "") -> list[Path]:
    """Write every figure whose runs are present. Returns the paths written."""
    outdir.mkdir(parents=True, exist_ok=True)
    out: list[Path] = []

    def p(name: str) -> Path:
        return outdir / f"{prefix}{name}.png"

    a, b = runs.get("sec41-sftc"), runs.get("sec41-nitsm")
    if a is not None and b is not None:
        out.append(three(p("fig08a-sec41-position"), "Fig. 8a: position and heading, no disturbance", a.t,
                         [(_lab(a), _pose(a)), (_lab(b), _pose(b))], AX3_POS, refs=_ref(a)))
        out.append(three(p("fig08b-sec41-control"), "Fig. 8b: control inputs tau_c, no disturbance", a.t,
                         [(_lab(a), _kn(a.out["tau_c"])), (_lab(b), _kn(b.out["tau_c"]))], AX3_TAU,
                         xlim=(0, 150)))
        out.append(three(p("fig09-sec41-errors"), "Fig. 9: tracking errors, no disturbance", a.t,
                         [(_lab(a), _err(a)), (_lab(b), _err(b))], AX3_ERR, refs=[0, 0, 0], inset=(30, 150)))
    a, b = runs.get("case1-sftc-smdo"), runs.get("case1-sftc-ado")
    if a is not None and b is not None:
        ref = _ref(a)
        out.append(three(p("fig10-case1-position"), "Fig. 10: position and heading, sea state 1", a.t,
                         [(_lab(a), _pose(a)), (_lab(b), _pose(b))], AX3_POS, refs=ref, inset=(100, 500)))
        out.append(three(p("fig11-case1-smdo-dhat"), "Fig. 11: disturbance estimate, SMDO (sea state 1)", a.t,
                         [("d_hat (SMDO)", _kn(a.out["d_hat"])), ("d (true)", _kn(a.d)),
                          ("L_d (fixed bound)", _kn(a.out["L_hat"]))], AX3_TAU))
        out.append(three(p("fig12-case1-ado-dhat"), "Fig. 12: disturbance estimate, ADO (sea state 1)", b.t,
                         [("d_hat (ADO)", _kn(b.out["d_hat"])), ("d (true)", _kn(b.d))], AX3_TAU))
        out.append(three(p("fig13-case1-ado-lhat"), "Fig. 13: upper-bound estimate L_hat, ADO (sea state 1)", b.t,
                         [("L_hat", _kn(b.out["L_hat"])), ("|d_hat|", _kn(np.abs(b.out["d_hat"])))], AX3_TAU))
        out.append(three(p("fig14-case1-control"), "Fig. 14: control inputs tau_c, sea state 1", a.t,
                         [(_lab(a), _kn(a.out["tau_c"])), (_lab(b), _kn(b.out["tau_c"]))], AX3_TAU))
    for name, nums, what in (("case2-ftc-ado", ("15", "16", "17"), "FTC with ADO"),
                             ("case2-ftc-ado-ads", ("18", "20", "21"), "FTC with ADO and ADS")):
        r = runs.get(name)
        if r is None:
            continue
        ref = _ref(r)
        out.append(three(p(f"fig{nums[0]}-{name}-position"), f"Fig. {nums[0]}: position and heading, {what} "
                         "(sea state 2)", r.t, [(what, _pose(r))], AX3_POS, refs=ref, inset=(100, 500)))
        out.append(three(p(f"fig{nums[1]}-{name}-tau"), f"Fig. {nums[1]}: tau_c and thruster forces tau_T, {what}",
                         r.t, [("tau_c", _kn(r.out["tau_c"])), ("tau_T (actual)", _kn(r.tau_hull))], AX3_TAU))
        out.append(thrusters_fig(p(f"fig{nums[2]}-{name}-thrusters"), f"Fig. {nums[2]}: thrust and azimuth of each "
                                 f"thruster, {what}", r))
    r = runs.get("case2-ftc-ado-ads")
    if r is not None:
        ev = errors_deg(r.out["e_v"])
        evt = errors_deg(r.out["e_v_tilde"])
        out.append(three(p("fig19-case2-ev"), "Fig. 19: velocity errors e_v and compensated e_v_tilde", r.t,
                         [("e_v", ev), ("e_v_tilde", evt)], ("e_u (m/s)", "e_v (m/s)", "e_r (deg/s)")))
        out.append(three(p("fig22-case2-dhat"), "Fig. 22: disturbance estimate, ADO (sea state 2)", r.t,
                         [("d_hat (ADO)", _kn(r.out["d_hat"])), ("d (true)", _kn(r.d))], AX3_TAU))
        out.append(three(p("fig23-case2-lhat"), "Fig. 23: upper-bound estimate L_hat, ADO (sea state 2)", r.t,
                         [("L_hat", _kn(r.out["L_hat"])), ("|d_hat|", _kn(np.abs(r.out["d_hat"])))], AX3_TAU))
        out.append(three(p("fig24-case2-sdo"), "Fig. 24: ADO sliding variable s_do", r.t,
                         [("s_do", r.out["s_do"])], ("s_do1 (m/s)", "s_do2 (m/s)", "s_do3 (rad/s)")))
        out.append(three(p("fig25-case2-sv"), "Fig. 25: TSM surface s_v of the controller", r.t,
                         [("s_v", r.out["s_v"])], ("s_v1", "s_v2", "s_v3")))
        out.append(three(p("fig26-case2-chi"), "ADS state chi (eq. 29): with ADS", r.t,
                         [("chi", r.out["chi"])], ("chi_1 (m/s)", "chi_2 (m/s)", "chi_3 (rad/s)")))
    v = runs.get("case2-ftc-ado-ads-clamp")
    if v is not None:
        ref = _ref(v)
        series = [("FTC + ADO + ADS, tau_c limited (fix)", _pose(v))]
        if r is not None:
            series.append(("FTC + ADO + ADS (paper)", _pose(r)))
        c0 = runs.get("case2-ftc-ado")
        if c0 is not None:
            series.append(("FTC + ADO (paper)", _pose(c0)))
        out.append(three(p("figV1-case2-fix-position"), "Fix variant (D-SIL-7): position and heading, sea state 2",
                         v.t, series, AX3_POS, refs=ref, inset=(100, 500)))
        out.append(three(p("figV2-case2-fix-tau"), "Fix variant: tau_c and thruster forces tau_T", v.t,
                         [("tau_c", _kn(v.out["tau_c"])), ("tau_T (actual)", _kn(v.tau_hull))], AX3_TAU))
        out.append(thrusters_fig(p("figV3-case2-fix-thrusters"), "Fix variant: thrust and azimuth of each thruster",
                                 v))
        chis = [("chi, fix", v.out["chi"])] + ([("chi, paper's ADS", r.out["chi"])] if r is not None else [])
        out.append(three(p("figV4-case2-fix-chi"), "Fix variant: ADS state chi", v.t, chis,
                         ("chi_1 (m/s)", "chi_2 (m/s)", "chi_3 (rad/s)")))
    return out


def sweep_fig(path: Path, rows: list[dict[str, object]]) -> Path:
    """Settle time against azimuth rate limit, one line per scheme and thrust rate (initial azimuth 0)."""
    fig, ax = plt.subplots(figsize=(7, 4))
    keys = sorted({(str(r["scheme"]), float(r["df_kN_s"])) for r in rows if float(r["alpha0_deg"]) == 0.0})  # type: ignore[arg-type]
    for j, (scheme, df) in enumerate(keys):
        pts = sorted((float(r["dalpha_deg_s"]), r["settle_time_s"]) for r in rows  # type: ignore[arg-type]
                     if r["scheme"] == scheme and float(r["df_kN_s"]) == df and float(r["alpha0_deg"]) == 0.0)  # type: ignore[arg-type]
        xs = [x for x, _ in pts]
        ys = [float(y) if y is not None else np.nan for _, y in pts]  # type: ignore[arg-type]
        ax.plot(xs, ys, STYLES[j % 4], marker="o", color=COLORS[j % len(COLORS)], label=f"{scheme}, {df:g} kN/s")
        for x, (_, y) in zip(xs, pts, strict=True):
            if y is None:
                ax.plot([x], [500], "x", color=COLORS[j % len(COLORS)], ms=9)
    ax.set_xlabel("azimuth rate limit (deg/s)")
    ax.set_ylabel("settle time (s)   [x at 500: never]")
    ax.set_ylim(0, 520)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    ax.set_title("Sensitivity of Case 2 to the thruster rate limits (initial azimuth 0)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# ---- at sea (D-SEA) -------------------------------------------------------------------------------------------------
def seagoing_figs(outdir: Path, base: str, runs: dict[str, Result]) -> list[Path]:
    """Figures of one seagoing scenario, ``runs`` keyed by column ("ideal", "raw", "estimator"; any subset):
    LF position/heading error of each; what the raw-fed law was given against the LF truth and the total motion;
    the PSD of the thrust commands with the wave band; thrust and azimuth of the raw-fed run."""
    from .metrics import WAVE_BAND, WELCH_NPERSEG
    from .waves import peak_period_s
    outdir.mkdir(parents=True, exist_ok=True)
    out: list[Path] = []
    first = next(iter(runs.values()))
    out.append(three(outdir / f"sea-{base}-error.png", f"{base}: LF position and heading error (true hull state)",
                     first.t, [(k, _err(r)) for k, r in runs.items()], AX3_ERR, refs=[0, 0, 0]))
    raw = runs.get("raw")
    if raw is not None and raw.eta_wf is not None:
        inp = raw.info["inputs"]
        t = raw.t
        sel = (t >= t[-1] - 60.0)
        lf = raw.eta[sel]

        def dev(x: np.ndarray) -> np.ndarray:
            d = np.array(x[sel] - lf, dtype=float)
            d[:, 2] = np.degrees((d[:, 2] + np.pi) % (2.0 * np.pi) - np.pi)
            return d

        series = [("first-order wave motion (true)", dev(raw.eta + raw.eta_wf)),
                  ("given to the law (raw feed)", dev(np.array(inp["eta"], dtype=float)))]
        if "eta_hat" in raw.out:
            series.append(("eta_hat (core)", dev(np.asarray(raw.out["eta_hat"], dtype=float))))
        out.append(three(outdir / f"sea-{base}-feed.png", f"{base}: measurement minus the LF truth, raw-fed run, "
                         "last 60 s", t[sel], series, ("dN (m)", "dE (m)", "dpsi (deg)"), refs=[0, 0, 0]))
    if first.scenario.sea.Hs_m > 0.0:
        from scipy.signal import welch
        fp = 1.0 / peak_period_s(first.scenario.sea.T01_s)
        fig, ax = plt.subplots(figsize=(8, 4))
        for j, (k, r) in enumerate(runs.items()):
            sel = r.t >= r.scenario.metrics_from_s - 1e-9
            x = r.out["f_cmd_N"][sel] / 1e3
            fs = 1.0 / float(np.median(np.diff(r.t)))
            f, P = welch(x, fs=fs, window="hann", nperseg=min(WELCH_NPERSEG, x.shape[0]), detrend="constant",
                         axis=0)
            ax.semilogy(f[1:], P[1:].mean(axis=1), STYLES[j % 4], color=COLORS[j % len(COLORS)], lw=1.1,
                        label=f"{k} (mean of thrusters)")
        ax.axvspan(fp / WAVE_BAND, fp * WAVE_BAND, color="0.85", label="wave band around 1/Tp")
        ax.set_xlabel("frequency (Hz)")
        ax.set_ylabel("PSD of f_cmd (kN^2/Hz)")
        ax.set_xlim(0, 0.5)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        ax.set_title(f"{base}: thrust command spectrum", fontsize=10)
        fig.tight_layout()
        path = outdir / f"sea-{base}-thrust-psd.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        out.append(path)
    for k in ("raw", "estimator"):
        rk = runs.get(k)
        if rk is not None:
            out.append(thrusters_fig(outdir / f"sea-{base}-{k}-thrusters.png",
                                     f"{base}, {k}: thrust and azimuth of each thruster", rk))
    return out


def conseq_fig(path: Path, runs: dict[str, Result], f_limit_m: float = 5.0) -> Path:
    """Online consequence analysis (docs/capability.md): per run, the worst single failure's utilisation
    (conseq_util), the present one (conseq_util_now), the alarm, and the radial position error."""
    fig, axes = plt.subplots(2, 1, figsize=(9.0, 6.5), sharex=True)
    for name, r in runs.items():
        t = r.t
        e = r.error()
        rad = np.hypot(e[:, 0], e[:, 1])
        line = axes[0].plot(t, r.out["conseq_util"], lw=1.2, label=f"{name}: worst failure")[0]
        axes[0].plot(t, r.out["conseq_util_now"], lw=0.8, ls="--", color=line.get_color(),
                     label=f"{name}: present set")
        on = np.nonzero(r.out["conseq_alarm"] > 0)[0]
        if len(on):
            axes[0].axvline(t[on[0]], color=line.get_color(), lw=0.8, ls=":")
            axes[1].axvline(t[on[0]], color=line.get_color(), lw=0.8, ls=":")
        axes[1].plot(t, rad, lw=1.0, color=line.get_color(), label=name)
    axes[0].axhline(1.0, color="k", lw=0.6)
    axes[0].set_ylim(0.0, 3.0)
    axes[0].set_ylabel("utilisation incl. margin")
    axes[0].legend(fontsize=7, loc="upper left")
    axes[1].axhline(f_limit_m, color="k", lw=0.6)
    axes[1].set_ylim(0.0, 3.0 * f_limit_m)
    axes[1].set_ylabel("radial error, m")
    axes[1].set_xlabel("t, s (dotted: consequence alarm raised)")
    axes[1].legend(fontsize=7, loc="upper left")
    fig.suptitle("Online consequence analysis in growing weather")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
