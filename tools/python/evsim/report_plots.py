"""The report's static figures (PNG, matplotlib): speed per cycle and zoomed, battery, energy per
cycle, regeneration, wheel power, the climate (with a cabin) and the Sankey of the energy groups.

Colours hold one meaning everywhere: the actual speed is a wide light blue line and the
reference a dashed red one drawn on top of it; the terminal voltage a wide orange line and the
bus voltage (a few millivolts below it) a thin dashed black one on top."""
import numpy as np
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402
from matplotlib.path import Path as MplPath  # noqa: E402
from matplotlib.patches import PathPatch  # noqa: E402

from .report_data import SANKEY_MIN_SHARE  # noqa: E402

DPI = 110
ZOOM_S = 1800.0            # first-window zoom and wheel-power window
REGEN_SOC = 0.95           # SOC a later cycle must start below to regenerate
ACTUAL = dict(color="#6baed6", lw=2.2)                  # v, T_shaft
REFERENCE = dict(color="#d62728", lw=1.1, ls=(0, (4, 2)))  # v_ref, T_ref, on top
TERMINAL = dict(color="#fd8d3c", lw=2.6)
BUS = dict(color="black", lw=0.8, ls=(0, (3, 2)))
SOC = dict(color="#2ca02c", lw=1.6)
CURRENT = dict(color="#9467bd", lw=0.8)
LOSS_COLOURS = ("#3182bd", "#e6550d", "#31a354", "#756bb1", "#636363", "#6baed6",
                "#fd8d3c", "#74c476", "#9e9ac8", "#969696", "#9ecae1", "#fdae6b")
OTHER_COLOUR = "#bdbdbd"
SOURCE_COLOUR = "#08519c"


def save(fig, path):
    """Save a figure as PNG at DPI and close it; return the file name."""
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path.name


def window(trace, t0, t1):
    """Boolean mask of trace rows with t0 <= time < t1."""
    t = trace["time"]
    return (t >= t0) & (t < t1)


def legend_above(ax, handles=None, ncol=4):
    """A legend above the plot area, so that it never covers data."""
    kw = dict(loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=ncol, frameon=False, fontsize=9)
    if handles is None:
        return ax.legend(**kw)
    return ax.legend(handles, [h.get_label() for h in handles], **kw)


def overlay_span(cyc):
    """How much of each cycle the overlay shows: the longest duration that occurs at least
    twice (a repeated cycle), else the longest cycle."""
    durations = [round(c.duration_s) for c in cyc]
    repeated = [d for d in durations if durations.count(d) > 1]
    return float(max(repeated or durations))


def plot_speed_cycles(trace, cyc, name, out):
    """Speed over each drive cycle, overlaid (time since the cycle's start), coloured from the
    first cycle to the last, with every distinct reference dashed on top; below it the speed
    error v - v_ref of each cycle, where the cycles differ. `cyc`: report_data.cycles."""
    span = overlay_span(cyc)
    t = trace["time"]
    cmap = plt.get_cmap("viridis")
    fig, (ax, ae) = plt.subplots(2, 1, figsize=(11, 7.0), height_ratios=(2.2, 1), sharex=True,
                                 layout="constrained")
    refs = {}
    for c in cyc:
        sl = slice(c.i0, c.i1)
        tc = t[sl] - c.t0_s
        keep = tc <= span
        colour = cmap(c.index / max(len(cyc) - 1, 1))
        v, vr = trace["v"][sl][keep] * 3.6, trace["v_ref"][sl][keep] * 3.6
        ax.plot(tc[keep], v, lw=2.0, color=colour, alpha=0.8)
        ae.plot(tc[keep], v - vr, lw=0.7, color=colour, alpha=0.7)
        refs.setdefault(np.round(vr, 2).tobytes(), (tc[keep], vr))  # each distinct reference once
    for tc, vr in refs.values():
        ax.plot(tc, vr, **REFERENCE)
    sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(1, max(len(cyc), 2)))
    bar = fig.colorbar(sm, ax=(ax, ae), label="cycle (1 = first)", pad=0.01)
    bar.ax.yaxis.get_major_locator().set_params(integer=True)
    ax.plot([], [], **REFERENCE, label="reference v_ref")
    ax.plot([], [], color=cmap(0.5), lw=2.0, label="actual v, one line per cycle")
    legend_above(ax)
    ax.set_xlim(0, span)
    ax.set_ylabel("speed (km/h)")
    ax.set_title(f"{name}: speed in each of the {len(cyc)} drive cycles, overlaid", loc="right",
                 fontsize=10, pad=20)
    ae.axhline(0.0, color="k", lw=0.5)
    ae.set_ylabel("v - v_ref (km/h)")
    ae.set_xlabel("time since the cycle's start (s)")
    for a in (ax, ae):
        a.grid(alpha=0.3)
    return save(fig, out / f"{name}_speed_cycles.png")


def plot_speed_zoom(trace, name, out):
    """Reference and actual speed (km/h) against time over the first ZOOM_S seconds."""
    m = window(trace, -np.inf, ZOOM_S)
    fig, ax = plt.subplots(figsize=(11, 4.2), layout="constrained")
    ax.plot(trace["time"][m], trace["v"][m] * 3.6, **ACTUAL, label="actual v")
    ax.plot(trace["time"][m], trace["v_ref"][m] * 3.6, **REFERENCE, label="reference v_ref")
    legend_above(ax)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("speed (km/h)")
    ax.set_title(f"{name}: speed, first {ZOOM_S:.0f} s", loc="right", fontsize=10, pad=20)
    ax.grid(alpha=0.3)
    return save(fig, out / f"{name}_speed_zoom.png")


def binned(x, y, edges):
    """Mean, minimum and maximum of y in each bin of x (NaN for empty bins)."""
    idx = np.digitize(x, edges) - 1
    n = len(edges) - 1
    ok = (idx >= 0) & (idx < n) & np.isfinite(y)
    mean, lo, hi = (np.full(n, np.nan) for _ in range(3))
    for k in np.unique(idx[ok]):
        yk = y[ok][idx[ok] == k]
        mean[k], lo[k], hi[k] = yk.mean(), yk.min(), yk.max()
    return mean, lo, hi


def plot_battery(trace, name, out):
    """SOC against distance (whole run); terminal and bus voltage over the first ZOOM_S s;
    the terminal voltage's per-kilometre range and mean against distance (whole run)."""
    s_km = trace["s"] / 1000.0
    fig, (a1, a2, a3) = plt.subplots(3, 1, figsize=(11, 9.5), layout="constrained")
    a1.plot(s_km, trace["soc"] * 100.0, **SOC, label="state of charge")
    a1.set_ylim(0, 105)
    a1.set_xlabel("distance (km)")
    a1.set_ylabel("SOC (%)")
    a1.set_title(f"{name}: state of charge over the run", loc="right", fontsize=10, pad=20)
    m = window(trace, -np.inf, ZOOM_S)
    a2.plot(trace["time"][m], trace["v_terminal"][m], **TERMINAL, label="terminal voltage")
    a2.plot(trace["time"][m], trace["v_bus"][m], **BUS, label="bus voltage (after the HV cable)")
    legend_above(a2)
    a2.set_xlabel("time (s)")
    a2.set_ylabel("voltage (V)")
    a2.set_title(f"first {ZOOM_S:.0f} s", loc="right", fontsize=10, pad=20)
    finite = s_km[np.isfinite(s_km)]
    top = finite.max() if finite.size else 0.0
    edges = np.linspace(0.0, max(top, 1e-3), int(min(max(top, 1.0), 400)) + 1)
    mean, lo, hi = binned(s_km, trace["v_terminal"], edges)
    mid = 0.5 * (edges[1:] + edges[:-1])
    a3.fill_between(mid, lo, hi, color=TERMINAL["color"], alpha=0.35, lw=0,
                    label="terminal voltage, range per bin")
    a3.plot(mid, mean, color="#a63603", lw=1.2, label="terminal voltage, mean per bin")
    legend_above(a3)
    a3.set_xlabel("distance (km)")
    a3.set_ylabel("voltage (V)")
    a3.set_title(f"whole run ({len(mid)} distance bins)", loc="right", fontsize=10, pad=20)
    for ax in (a1, a2, a3):
        ax.grid(alpha=0.3)
    return save(fig, out / f"{name}_battery.png")


def plot_cycle_energy(cyc, name, out):
    """Energy per kilometre drawn from the OCV source in each drive cycle, and the SOC at its
    start: the first cycles, run above REGEN_SOC without regeneration, stand out."""
    fig, ax = plt.subplots(figsize=(11, 4.0), layout="constrained")
    k = np.array([c.index + 1 for c in cyc])
    whkm = np.array([c.wh_per_km for c in cyc])
    bars = ax.bar(k, whkm, color="#3182bd", width=0.8,
                  label="energy drawn from the OCV source per km")
    ax.set_xlabel("cycle (1 = first; the last one may be cut short by the stop)")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_ylabel("Wh/km")
    ax.grid(alpha=0.3, axis="y")
    ax2 = ax.twinx()
    ax2.plot(k, [c.soc0 * 100 for c in cyc], "o-", ms=3, **{**SOC, "lw": 1.0},
             label="SOC at the cycle's start")
    ax2.set_ylabel("SOC (%)")
    ax2.set_ylim(0, 105)
    legend_above(ax, [bars, ax2.get_lines()[0]])
    ax.set_title(f"{name}: energy per cycle", loc="right", fontsize=10, pad=20)
    return save(fig, out / f"{name}_cycle_energy.png")


def regen_cycle(cyc):
    """The first cycle after the first one that starts below REGEN_SOC, or None."""
    for c in cyc[1:]:
        if c.soc0 < REGEN_SOC:
            return c
    return None


def plot_regen(trace, cyc, name, out, later):
    """Torque request, motor-1 shaft torque and battery current over the first drive cycle
    (from a full pack: no regeneration while the SOC is at or above the driver's soc_regen)
    and, when `later` is a cycle, over that regenerating one."""
    shown = [cyc[0]] + ([later] if later is not None else [])
    fig, axes = plt.subplots(len(shown), 1, figsize=(11, 4.2 * len(shown)), squeeze=False,
                             layout="constrained")
    for ax, c in zip(axes[:, 0], shown):
        sl = slice(c.i0, c.i1)
        t = trace["time"][sl]
        ax.plot(t, trace["T_shaft_1"][sl], **{**ACTUAL, "lw": 1.6}, label="shaft torque motor 1")
        ax.plot(t, trace["T_ref"][sl], **REFERENCE, label="torque request T_ref")
        ax.axhline(0.0, color="k", lw=0.5)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("torque (N·m)")
        ax.grid(alpha=0.3)
        ax2 = ax.twinx()
        ax2.plot(t, trace["i_batt"][sl], **CURRENT, alpha=0.6, label="battery current")
        ax2.set_ylabel("battery current (A)")
        ax.set_zorder(ax2.get_zorder() + 1)  # the torques above the current
        ax.patch.set_visible(False)
        kind = ("the first, from a full pack" if c.index == 0 else
                f"the first to start below {100 * REGEN_SOC:.0f} % SOC")
        ax.set_title(f"cycle {c.index + 1}, {c.t0_s:.0f}–{c.t0_s + c.duration_s:.0f} s, {kind} "
                     f"(SOC at start {100 * c.soc0:.1f} %)", loc="right", fontsize=10, pad=20)
        legend_above(ax, ax.get_lines()[:2] + ax2.get_lines(), ncol=3)
    return save(fig, out / f"{name}_regen.png")


def has_cabin(trace):
    """Whether the run's system had a cabin: its temperature is 0 (or absent) without one."""
    t = trace["T_cabin"]
    return bool(np.any(np.isfinite(t) & (t > 0.0)))


def plot_climate(trace, name, out):
    """Cabin and pack temperature (degC) and the HVAC's electric power (kW) over the run."""
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(11, 6.5), layout="constrained", sharex=True)
    minutes = trace["time"] / 60.0
    a1.plot(minutes, trace["T_cabin"] - 273.15, color="#d62728", lw=1.4, label="cabin air")
    a1.plot(minutes, trace["T_batt"] - 273.15, color="#2ca02c", lw=1.4, label="pack")
    legend_above(a1, ncol=2)
    a1.set_ylabel("temperature (degC)")
    a1.set_title(f"{name}: cabin and pack", loc="right", fontsize=10, pad=20)
    a2.plot(minutes, trace["P_hvac"] / 1000.0, color="#9467bd", lw=0.9)
    a2.set_xlabel("time (min)")
    a2.set_ylabel("HVAC electric power (kW)")
    for ax in (a1, a2):
        ax.grid(alpha=0.3)
    return save(fig, out / f"{name}_climate.png")


def plot_wheel_power(trace, name, out):
    """Power at the wheels (kW) over the first ZOOM_S seconds."""
    m = window(trace, -np.inf, ZOOM_S)
    fig, ax = plt.subplots(figsize=(11, 4.0), layout="constrained")
    ax.plot(trace["time"][m], trace["P_wheel"][m] / 1000.0, lw=0.8, color="tab:purple")
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("power at the wheels (kW)")
    ax.set_title(f"{name}: power at the wheels (first {ZOOM_S:.0f} s)", loc="right", fontsize=10,
                 pad=20)
    ax.grid(alpha=0.3)
    return save(fig, out / f"{name}_wheel_power.png")


def band(ax, x0, x1, y0a, y0b, y1a, y1b, colour):
    """A Sankey band from [y0a, y0b] at x0 to [y1a, y1b] at x1, its edges cubic curves."""
    xm = 0.5 * (x0 + x1)
    verts = [(x0, y0a), (xm, y0a), (xm, y1a), (x1, y1a), (x1, y1b), (xm, y1b), (xm, y0b),
             (x0, y0b), (x0, y0a)]
    codes = [MplPath.MOVETO] + [MplPath.CURVE4] * 3 + [MplPath.LINETO] + [MplPath.CURVE4] * 3 + \
        [MplPath.CLOSEPOLY]
    ax.add_patch(PathPatch(MplPath(verts, codes), facecolor=colour, edgecolor="none", alpha=0.55))


def spread(centres, gap, lo, hi):
    """Label positions near `centres` (sorted top to bottom) at least `gap` apart, within
    [lo, hi]: pushed down where they crowd, then the whole column up if it ran past lo."""
    ys = []
    for c in centres:
        ys.append(min(c, ys[-1] - gap) if ys else min(c, hi))
    overshoot = lo - ys[-1] if ys else 0.0
    if overshoot > 0:
        ys = [y + overshoot for y in ys]
        for i in range(len(ys) - 2, -1, -1):  # keep the top ones from rising past hi
            ys[i] = max(ys[i], ys[i + 1] + gap)
    return ys


def draw_sankey(ax, flows, title):
    """Draw flows (report_data.SankeyFlows) on ax: the OCV source (and any inflow such as
    downhill grade work) on the left, one band per drawn group to a node on the right, each
    labelled with its energy and share. Returns the text artists (for the overlap test)."""
    outs = sorted((g for g in flows.drawn if g.kwh > 0), key=lambda g: -g.kwh)
    ins = [g for g in flows.drawn if g.kwh < 0]
    total_out = sum(g.kwh for g in outs)
    total_in = flows.source_kwh + sum(-g.kwh for g in ins)
    height = max(total_out, total_in)
    gap = 0.025 * height
    right_h = total_out + gap * max(len(outs) - 1, 0)
    x0, x1, w = 0.0, 1.0, 0.03
    colours = iter(LOSS_COLOURS)
    texts = []
    # Left: the source at the bottom, inflows stacked on it; the stack centred on the right's.
    y = (right_h - total_in) / 2.0
    left = []
    for g, e, colour in [(None, flows.source_kwh, SOURCE_COLOUR)] + \
            [(g, -g.kwh, OTHER_COLOUR) for g in ins]:
        ax.add_patch(plt.Rectangle((x0 - w, y), w, e, color=colour))
        label = ("drawn from the OCV source (E_ocv)" if g is None else g.label)
        texts.append(ax.text(x0 - w - 0.01, y + e / 2, f"{label}\n{e:.3f} kWh", ha="right",
                             va="center", fontsize=9))
        left.append([y + e, y])  # top, bottom; bands leave from the top down
        y += e
    # Right: outflows top to bottom, largest first; the left stack feeds them in that order.
    top = right_h
    cursor = y  # the top of the left stack
    centres, nodes = [], []
    for g in outs:
        colour = OTHER_COLOUR if g.kind == "other" else next(colours, LOSS_COLOURS[-1])
        ax.add_patch(plt.Rectangle((x1, top - g.kwh), w, g.kwh, color=colour))
        band(ax, x0, x1, cursor, cursor - g.kwh, top, top - g.kwh, colour)
        centres.append(top - g.kwh / 2)
        nodes.append(g)
        cursor -= g.kwh
        top -= g.kwh + gap
    label_gap = 0.052 * height
    ys = spread(centres, label_gap, 0.0, right_h)
    for g, yc, yl in zip(nodes, centres, ys):
        texts.append(ax.text(x1 + w + 0.05, yl, f"{g.label}: {g.kwh:.3f} kWh "
                             f"({100 * flows.share(g):.1f} %)", ha="left", va="center",
                             fontsize=9))
        ax.plot([x1 + w + 0.005, x1 + w + 0.045], [yc, yl], color="0.5", lw=0.6)
    ax.set_xlim(-0.75, 1.95)
    ax.set_ylim(min(0.0, (right_h - total_in) / 2.0) - 0.5 * label_gap,
                max(right_h, (right_h + total_in) / 2.0) + 0.5 * label_gap)
    ax.set_axis_off()
    texts.append(ax.set_title(title, fontsize=11))
    return texts


def sankey_figure(flows, name):
    """The Sankey of one run as a figure and its text artists."""
    n = max(len(flows.drawn), 1)
    fig, ax = plt.subplots(figsize=(11, max(4.5, 0.42 * n + 2.0)), layout="constrained")
    title = (f"{name}: where the {flows.source_kwh:.2f} kWh drawn from the OCV source went "
             f"(flows under {100 * SANKEY_MIN_SHARE:g} % in the table below)")
    texts = draw_sankey(ax, flows, title)
    return fig, texts


def plot_sankey(flows, name, out):
    """The Sankey PNG of one run; its file name."""
    fig, _ = sankey_figure(flows, name)
    return save(fig, out / f"{name}_sankey.png")

