"""Every figure of the reports (the one plotting module): matplotlib, off-screen, PNG.

Each function draws from result records (io/results.py) and analysis tables (analysis/), writes one
PNG and returns its path. Axes carry units; legends name the scenarios.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import networkx as nx  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

from ..analysis.metrics import METRIC_UNITS, METRICS  # noqa: E402
from ..analysis.wave_intensity import WAVE_NAMES, WAVES  # noqa: E402
from ..io.atomic import atomic_path  # noqa: E402
from ..physics.boundary import BoundaryContext  # noqa: E402
from ..units import MMHG_DYN_CM2  # noqa: E402

DPI = 90
WAVE_COLOURS = {"FCW": "#c0392b", "FEW": "#2471a3", "BCW": "#e67e22", "BEW": "#17a589"}
POSITIONS = ((0.0, "inlet"), (0.5, "midpoint"), (1.0, "outlet"))
METRIC_DOC = {m.name: m.doc.split(" (")[0] for m in METRICS}


def _save(fig, path: Path) -> Path:
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=DPI, format="png")
    plt.close(fig)
    return path


def _store_stride(rec) -> int:
    """Plot at about 1 ms: a probe series at every solver step has ~70 000 samples per cycle."""
    return max(1, int(round(1e-3 / rec.sample_dt_s)))


def _row_axes(n_rows: int, n_cols: int = 1, *, width: float, row_height: float, top_in: float = 0.6,
              bottom_in: float = 0.6, left_in: float = 0.95, right_in: float = 0.25, wspace: float = 0.28):
    """A figure of n_rows x n_cols axes sharing x, with margins fixed in inches: a layout engine
    (tight_layout) measures every tick label of every axes, which dominates the cost of the tall per-vessel
    figures."""
    height = n_rows * row_height + top_in + bottom_in
    fig, axes = plt.subplots(n_rows, n_cols, figsize=(width, height), squeeze=False, sharex=True,
                             gridspec_kw=dict(left=left_in / width, right=1 - right_in / width,
                                              top=1 - top_in / height, bottom=bottom_in / height,
                                              hspace=0.35 / row_height, wspace=wspace))
    return fig, (axes[:, 0] if n_cols == 1 else axes)


def _scenario_colours(names):
    cmap = plt.get_cmap("viridis")
    n = max(len(names) - 1, 1)
    return {s: cmap(0.9 * i / n) for i, s in enumerate(names)}


def layered_layout(g, roots) -> dict:
    """Node positions in layers by graph distance from the inlets (x), spread within each layer (y) in
    the order of their neighbours in the previous layer, so a tree reads left to right without crossings."""
    depth = {}
    frontier = [r for r in roots if r in g]
    for r in frontier:
        depth[r] = 0
    while frontier:
        nxt = []
        for n in frontier:
            for m in sorted(g.neighbors(n)):
                if m not in depth:
                    depth[m] = depth[n] + 1
                    nxt.append(m)
        frontier = nxt
    for n in g.nodes:  # nodes no inlet reaches (Case.validate refuses these; keep the plot total)
        depth.setdefault(n, 0)
    pos = {}
    for d in range(max(depth.values()) + 1):
        layer = [n for n in g.nodes if depth[n] == d]
        prev = [pos[m][1] for n in layer for m in g.neighbors(n) if m in pos]
        key = {n: np.mean([pos[m][1] for m in g.neighbors(n) if m in pos] or [0.0]) for n in layer}
        layer.sort(key=lambda n: (key[n], n))
        span = max(len(layer) - 1, 1)
        centre = float(np.mean(prev)) if prev else 0.0
        for i, n in enumerate(layer):
            pos[n] = (float(d), centre + (i - 0.5 * (len(layer) - 1)) * 2.0 / span if len(layer) > 1 else centre)
    return pos


def network_schematic(case, path: Path) -> Path:
    """The vessel graph: nodes (inlets, outlets, junctions) and vessels labelled with name, length and radius."""
    g = nx.MultiGraph()
    for v in case.network.vessels:
        g.add_edge(v.from_node, v.to_node, key=v.name, vessel=v)
    inlets = {b.node for b in case.inlets}
    outlets = {b.node for b in case.boundaries if b.node not in inlets}
    pos = layered_layout(nx.Graph(g), sorted(inlets))
    n = g.number_of_edges()
    fig, ax = plt.subplots(figsize=(min(4.0 + 1.8 * max(x for x, _ in pos.values()), 13), 4.5 + 0.15 * n))
    for (a, b, key, d) in g.edges(keys=True, data=True):
        v = d["vessel"]
        (x0, y0), (x1, y1) = pos[a], pos[b]
        r_mm = 10 * 0.5 * (v.r_proximal_cm + v.r_distal_cm)
        ax.plot([x0, x1], [y0, y1], "-", color="#b03a2e" if v.stenoses else "#34495e", lw=1.0 + 2.0 * r_mm,
                alpha=0.8, solid_capstyle="round")
        ax.annotate("", xy=(x0 + 0.55 * (x1 - x0), y0 + 0.55 * (y1 - y0)),
                    xytext=(x0 + 0.45 * (x1 - x0), y0 + 0.45 * (y1 - y0)),
                    arrowprops=dict(arrowstyle="->", color="white", lw=1.2))
        lesion = "".join(f"\n{100 * s.area_reduction:.0f} % stenosis ({s.at})" for s in v.stenoses
                         if s.area_reduction > 0)
        ax.text(0.5 * (x0 + x1), 0.5 * (y0 + y1), f"{v.name}\n{10 * v.length_cm:.0f} mm, r {r_mm:.2f} mm{lesion}",
                fontsize=7.5, ha="center", va="center",
                bbox=dict(boxstyle="round,pad=0.2", fc="white", ec="#aab7b8", alpha=0.9))
    for node, (x, y) in pos.items():
        kind = "inlet" if node in inlets else "outlet" if node in outlets else "junction"
        colour = {"inlet": "#1e8449", "outlet": "#7d3c98", "junction": "#566573"}[kind]
        ax.plot(x, y, "o", ms=9 if kind != "junction" else 6, color=colour, zorder=3)
        if kind != "junction":
            b = case.boundary_at(node)
            ax.annotate(f"{kind}: {b.kind}", (x, y), textcoords="offset points", xytext=(6, -12), fontsize=7,
                        color=colour)
    ax.set_title(f"{case.name.split('/')[0]}: vessel network, {len(case.network.vessels)} vessels\n"
                 "arrows point from x = 0 to x = L; line width grows with the radius", fontsize=9)
    ax.set_axis_off()
    fig.tight_layout()
    return _save(fig, path)


def pressure_flow_positions(rec, path: Path) -> Path:
    """Pressure and flow over the last cycle at each vessel's inlet, midpoint and outlet (one scenario)."""
    vessels = rec.vessel_names
    st = _store_stride(rec)
    fig, axes = _row_axes(len(vessels), 2, width=10.0, row_height=1.9)
    t = rec.t_s[::st]
    for i, name in enumerate(vessels):
        L = rec.case.network.vessel(name).length_cm
        for frac, label in POSITIONS:
            k = rec.nearest_probe(name, frac * L)
            axes[i, 0].plot(t, rec.p_dyn_cm2[k, ::st] / MMHG_DYN_CM2, label=label)
            axes[i, 1].plot(t, rec.q_ml_s[k, ::st], label=label)
        axes[i, 0].set_ylabel(f"{name}\np [mmHg]")
        axes[i, 1].set_ylabel(f"q [ml/s]\n(L = {L:.1f} cm)")
        for ax in axes[i]:
            ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t [s] (last cycle)")
    # one legend for the figure: a legend per row costs more to lay out than the row's lines
    handles, _ = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, ["inlet (x = 0)", "midpoint (probe nearest L/2)", "outlet (x = L)"], loc="upper right",
               ncol=3, fontsize=7.5, frameon=False, bbox_to_anchor=(1 - 0.25 / fig.get_figwidth(),
                                                                   1 - 0.35 / fig.get_figheight()))
    fig.suptitle(f"Pressure and flow along each vessel, scenario {rec.scenario}", fontsize=10,
                 x=0.3, y=1 - 0.25 / fig.get_figheight())
    return _save(fig, path)


def scenario_overlays(records, path: Path) -> Path:
    """Midpoint pressure and flow of every vessel, one line per scenario."""
    vessels = records[0].vessel_names
    colours = _scenario_colours([r.scenario for r in records])
    legend_rows = -(-len(records) // 4)
    # the legend above the axes (in an axes it hides the lines of a one-vessel patient)
    fig, axes = _row_axes(len(vessels), 2, width=10.0, row_height=1.9, top_in=0.7 + 0.17 * legend_rows)
    for rec in records:
        st = _store_stride(rec)
        for i, name in enumerate(vessels):
            k = rec.midpoint(name)
            axes[i, 0].plot(rec.t_s[::st], rec.p_dyn_cm2[k, ::st] / MMHG_DYN_CM2, color=colours[rec.scenario],
                            label=rec.scenario)
            axes[i, 1].plot(rec.t_s[::st], rec.q_ml_s[k, ::st], color=colours[rec.scenario], label=rec.scenario)
    for i, name in enumerate(vessels):
        axes[i, 0].set_ylabel(f"{name} (mid)\np [mmHg]")
        axes[i, 1].set_ylabel("q [ml/s]")
        for ax in axes[i]:
            ax.grid(alpha=0.3)
    handles, labels = axes[0, 1].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=min(4, len(records)), fontsize=7, frameon=False,
               bbox_to_anchor=(0.5, 1 - 0.42 / fig.get_figheight()))
    for ax in axes[-1]:
        ax.set_xlabel("t [s] (last cycle)")
    fig.suptitle("Midpoint pressure and flow across scenarios", fontsize=10, y=1 - 0.15 / fig.get_figheight())
    return _save(fig, path)


def wave_intensity_grid(records, wia_series: dict, path: Path) -> Path:
    """Separated wave intensity dI/dt^2 at each vessel's midpoint: one row per vessel, the scenarios side by
    side along the row (each over its own last cycle) on one shared intensity scale. `wia_series` maps each
    record's scenario to its analysis table (analysis/tables.py, wia_series).

    One axes per vessel rather than one per vessel and scenario: a 16-vessel, 5-scenario patient would need
    80 axes, and matplotlib's cost grows with the number of axes (ticks, layout), not with the lines; a
    cohort renders this figure once per patient."""
    vessels = records[0].vessel_names
    period = max(float(r.t_s[-1] - r.t_s[0]) for r in records)
    gap = 0.12 * period
    offsets = [j * (period + gap) for j in range(len(records))]
    fig, axes = _row_axes(len(vessels), width=max(2.4 * len(records) + 1.6, 8.0), row_height=1.7,
                          top_in=0.9, bottom_in=0.85)
    sites = [dict(tuple(wia_series[rec.scenario].groupby("vessel", sort=False))) for rec in records]
    for i, name in enumerate(vessels):
        ax = axes[i]
        for j, site in enumerate(sites):
            t = site[name]["t_s"].to_numpy() + offsets[j]
            for w in WAVES:
                ax.plot(t, site[name][f"{w}_W_m2_s2"].to_numpy() / 1e3, color=WAVE_COLOURS[w], lw=0.9,
                        label=f"{w} ({WAVE_NAMES[w]})" if j == 0 else None)
        for j in range(1, len(records)):
            ax.axvline(offsets[j] - 0.5 * gap, color="#7f8c8d", lw=0.8)
        ax.axhline(0, color="k", lw=0.5)
        ax.grid(alpha=0.3)
        ax.set_xlim(-0.02 * period, offsets[-1] + period * 1.02)
        ax.set_ylabel(f"{name} (mid)\ndI/dt² [kW/m²/s²]", fontsize=8)
        ax.tick_params(labelsize=7)
    local = [v for v in MaxNLocator(nbins=3, steps=[1, 2, 2.5, 5, 10]).tick_values(0.0, period)
             if -1e-9 <= v <= period * (1 + 1e-9)]
    # the axes share x: these ticks stand on every row, their labels only on the last
    axes[-1].set_xticks([o + v for o in offsets for v in local], [f"{v:g}" for _ in offsets for v in local])
    for j, rec in enumerate(records):
        axes[0].text(offsets[j] + 0.5 * period, 1.02, rec.scenario, transform=axes[0].get_xaxis_transform(),
                     ha="center", va="bottom", fontsize=8)
    axes[-1].set_xlabel("t [s] within each scenario's last cycle")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=7.5, frameon=False)
    # two lines: on a two-scenario patient the figure is only 8 inches wide
    first = sites[0][vessels[0]]["t_s"].to_numpy()
    drawn_ms = (first[1] - first[0]) * 1e3 if first.size > 1 else records[0].sample_dt_s * 1e3
    sampling = f"from samples every {records[0].sample_dt_s * 1e3:.3g} ms" + (
        f", drawn as means over {drawn_ms:.2g} ms" if drawn_ms > 1.5e3 * records[0].sample_dt_s else "")
    fig.suptitle("Separated wave intensity at the vessel midpoints (forward dI+ > 0, backward dI- < 0)\n"
                 f"{sampling}; scenarios side by side", fontsize=9,
                 y=1 - 0.15 / fig.get_figheight())
    return _save(fig, path)


def outlet_impedance(records, path: Path, n_harmonics: int = 20) -> Path:
    """Modulus and phase of every distinct outlet's input impedance at the period's harmonics (thesis
    figure 3.4); for a structured tree the tree's own Z (solid) and the fit the solver uses (dashed)."""
    fig, (am, ap) = plt.subplots(1, 2, figsize=(11, 4.2))
    seen = set()
    for rec in records:
        case = rec.case
        ctx = BoundaryContext(rho_g_cm3=case.blood.density_g_cm3, mu_g_cm_s=case.blood.viscosity_g_cm_s,
                              period_s=case.period_s)
        w = 2 * np.pi * np.arange(0, n_harmonics + 1) / case.period_s
        f_hz = w / (2 * np.pi)
        for b in case.boundaries:
            if b.role != "impedance" or b in seen:
                continue
            seen.add(b)
            label = f"{b.kind} at {b.node}" + (f" ({rec.scenario})" if len(records) > 1 else "")
            Z = np.array([b.impedance(x, ctx) for x in w])
            if b.kind == "structured_tree":
                Ze = b.exact_impedance(w, ctx)
                (line,) = am.plot(f_hz, np.abs(Ze), "o-", ms=3, label=f"{label}: tree")
                ap.plot(f_hz, np.angle(Ze), "o-", ms=3, color=line.get_color())
                am.plot(f_hz, np.abs(Z), "--", color=line.get_color(), label=f"{label}: fit used by the solver")
                ap.plot(f_hz, np.angle(Z), "--", color=line.get_color())
            else:
                (line,) = am.plot(f_hz, np.abs(Z), "s-", ms=3, label=label)
                ap.plot(f_hz, np.angle(Z), "s-", ms=3, color=line.get_color())
    am.set_xlabel("frequency [Hz]")
    am.set_ylabel("|Z| [dyn s/cm⁵]")
    ap.set_xlabel("frequency [Hz]")
    ap.set_ylabel("phase of Z [rad]")
    for ax in (am, ap):
        ax.grid(alpha=0.3)
    am.legend(fontsize=7)
    fig.suptitle("Outlet input impedance at the harmonics of the period", fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def metrics_vs_area_reduction(metrics, path: Path) -> Path:
    """Mean pressure, mean flow, flow share and pulsatility index against stenosis area reduction."""
    panels = (("p_mean_mmHg", "mean pressure [mmHg]"), ("q_mean_ml_s", "mean flow [ml/s]"),
              ("flow_share", "share of total inflow [-]"), ("pulsatility_index", "pulsatility index [-]"))
    fig, axes = plt.subplots(2, 2, figsize=(10, 7))
    colours = {v: f"C{i % 10}" for i, v in enumerate(dict.fromkeys(metrics["vessel"]))}
    styles = ["-", "--", ":", "-."]
    # one line per vessel and group of scenarios that differ only in area reduction: the hand-written ones
    # per outlet model (Windkessels, trees), each sweep per variant
    outlets = metrics["outlets"].fillna("") if "outlets" in metrics else metrics["sweep"].map(lambda _: "")
    keys = list(zip(metrics["sweep"].fillna(""), metrics["variant"].fillna(""), outlets))
    groups = list(dict.fromkeys(keys))
    several_outlets = len({k[2] for k in groups}) > 1
    for ax, (col, label) in zip(axes.flat, panels):
        for gi, (sweep, variant, out) in enumerate(groups):
            sel = np.array([k == (sweep, variant, out) for k in keys])
            for name, grp in metrics[sel].groupby("vessel", sort=False):
                g = grp.sort_values("area_reduction")
                tag = f" ({sweep}: {variant})" if sweep else (f" ({out})" if several_outlets else "")
                ax.plot(100 * g["area_reduction"], g[col], styles[gi % len(styles)], marker="o" if not sweep else ".",
                        ms=4, lw=1.5 if not sweep else 1.0, color=colours[name], label=f"{name}{tag}")
        ax.set_xlabel("stenosis area reduction [%]")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=6.5, ncol=2 if len(groups) < 3 else 3, title="vessel (midpoint)", title_fontsize=7)
    fig.suptitle("Metrics against area reduction (thesis figure 6.13)", fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def cohort_distributions(summary, path: Path, metrics=("p_mean_mmHg", "q_mean_ml_s", "pulsatility_index",
                                                       "flow_share")) -> Path:
    """Distribution of key metrics across patients and scenarios, per vessel label."""
    labels = sorted(summary["label"].fillna(summary["vessel"]).unique())
    fig, axes = plt.subplots(len(metrics), 1, figsize=(max(8, 0.55 * len(labels) + 2), 2.6 * len(metrics)),
                             squeeze=False)
    key = summary["label"].fillna(summary["vessel"])
    lesion = summary["area_reduction"] > 0
    rng = np.random.default_rng(0)
    for ax, col in zip(axes[:, 0], metrics):
        data = [summary.loc[key == lab, col].dropna().to_numpy() for lab in labels]
        ax.boxplot([d if len(d) else [np.nan] for d in data], tick_labels=labels, showfliers=False)
        for i, lab in enumerate(labels):
            for sel, colour, name in ((~lesion, "#2471a3", "no stenosis"), (lesion, "#c0392b", "with a stenosis")):
                d = summary.loc[(key == lab) & sel, col].dropna().to_numpy()
                ax.plot(i + 1 + 0.1 * rng.standard_normal(len(d)), d, ".", color=colour, alpha=0.7, ms=5,
                        label=name if i == 0 else None)
        ax.set_ylabel(f"{METRIC_DOC[col]}\n[{METRIC_UNITS[col]}]", fontsize=8)
        ax.grid(alpha=0.3, axis="y")
        ax.tick_params(axis="x", labelrotation=45, labelsize=7)
    axes[0, 0].legend(fontsize=7, loc="best")
    fig.suptitle(f"Key metrics across {summary['patient'].nunique()} patients and their scenarios "
                 "(vessel midpoints; dots = one scenario of one patient)", fontsize=10)
    fig.tight_layout()
    return _save(fig, path)
