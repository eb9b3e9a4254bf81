"""Every figure of the reports (the one plotting module): matplotlib, off-screen, PNG.

Each function draws from results (result.py) and analysis tables (analysis/), computing nothing itself,
writes one PNG and returns its path. Axes carry units; legends name the scenarios.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from ..analysis.metrics import METRIC_UNITS, METRICS
from ..analysis.wave_intensity import WAVE_NAMES, WAVES
from ..io.atomic import atomic_path
from ..units import MMHG_DYN_CM2


class _Pyplot:
    """matplotlib.pyplot with the off-screen Agg backend, imported when the first figure is drawn: the
    commands that draw none (`cow-pipeline --help`, the stages before the report) do not pay its ~0.6 s."""

    def __getattr__(self, name):
        import matplotlib  # deferred: ~0.6 s with pyplot, needed only to draw

        matplotlib.use("Agg")
        import matplotlib.pyplot  # deferred: as above

        return getattr(matplotlib.pyplot, name)


plt = _Pyplot()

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


#: the render process of network_render (a script run by its path: it imports no module of the package)
NETWORK_RENDER_SCRIPT = Path(__file__).with_name("network_render.py")


def network_render(vtp_path: Path, path: Path, *, timeout_s: float = 120.0) -> tuple[Path | None, str]:
    """A rendered view of a result folder's network.vtp (io/vtk_network.py), coloured by mean pressure:
    pyvista off-screen through EGL in its own process (report/network_render.py), so that a graphics
    driver failure cannot take the report down. Returns (path, '') or (None, the reason it failed)."""
    path = Path(path)
    env = dict(os.environ, PYVISTA_OFF_SCREEN="true", VTK_DEFAULT_OPENGL_WINDOW="vtkEGLRenderWindow")
    try:
        with atomic_path(path) as tmp:  # a failed render leaves no file (the error undoes the rename)
            cmd = [sys.executable, str(NETWORK_RENDER_SCRIPT), str(vtp_path), str(tmp)]
            p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s, env=env)
            if p.returncode != 0 or not tmp.stat().st_size:
                tail = (p.stderr or p.stdout).strip().splitlines()[-1:] or [f"exit status {p.returncode}"]
                raise RuntimeError(tail[0][:200])
    except (subprocess.TimeoutExpired, OSError, RuntimeError) as e:
        return None, f"the network render failed ({type(e).__name__}: {e})"
    return path, ""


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


def _inner_x_off(axes) -> None:
    """Hide the x axis of every row but the last of a _row_axes figure (its labels are hidden anyway: the
    axes share x) and draw its grid lines by hand at the last row's ticks. An axis's ticks are most of an
    axes' drawing cost (measured: a 24 x 2 figure draws in 2.8 instead of 3.7 s), and a large network's
    figures have 24 rows. Call after the x limits and ticks are final."""
    grid = axes if axes.ndim == 2 else axes[:, None]
    for col in range(grid.shape[1]):
        bottom = grid[-1, col]
        lo, hi = sorted(bottom.get_xlim())
        ticks = [x for x in bottom.get_xticks() if lo <= x <= hi]
        for ax in grid[:-1, col]:
            ax.xaxis.set_visible(False)
            for x in ticks:
                ax.axvline(x, color="#b0b0b0", lw=0.8, alpha=0.3, zorder=0.5)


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


def network_schematic(case, path: Path, labelled=None, positions: dict | None = None) -> Path:
    """The vessel graph: nodes (inlets, outlets, junctions) and vessels labelled with name, length and radius
    (only the vessels in `labelled`, when given: the labels of a large network would cover each other).
    `positions`: node -> (x, y) in mm, drawn to scale (a network without coordinates: network.vtp's
    schematic layout, io/vtk_network.schematic_node_positions); None: a layered graph layout."""
    import networkx as nx  # deferred: ~0.2 s, only for the schematic's layout

    g = nx.MultiGraph()
    for v in case.network.vessels:
        g.add_edge(v.from_node, v.to_node, key=v.name, vessel=v)
    inlets = {b.node for b in case.inlets}
    outlets = {b.node for b in case.boundaries if b.node not in inlets}
    n = g.number_of_edges()
    if positions is None:
        pos = layered_layout(nx.Graph(g), sorted(inlets))
        # a large network's schematic keeps a bounded height: its labels are only those of `labelled`
        size = (min(4.0 + 1.8 * max(x for x, _ in pos.values()), 13), min(4.5 + 0.15 * n, 9.0))
    else:
        pos = {node: (float(xy[0]), float(xy[1])) for node, xy in positions.items()}
        xs, ys = [x for x, _ in pos.values()], [y for _, y in pos.values()]
        width = min(max(6.0, 0.08 * (max(xs) - min(xs)) + 3.0), 13.0)  # inches; to scale, rows 20 mm apart
        # the axes to the drawing's aspect (equal scales), plus the title's three lines
        size = (width, min(max(3.5, width * (max(ys) - min(ys)) / max(max(xs) - min(xs), 1.0) + 1.6), 9.0))
    fig, ax = plt.subplots(figsize=size)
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
        if labelled is not None and v.name not in labelled:
            continue
        ax.text(0.5 * (x0 + x1), 0.5 * (y0 + y1), f"{v.name}\n{10 * v.length_cm:.0f} mm, r {r_mm:.2f} mm{lesion}",
                fontsize=7.5, ha="center", va="center",
                bbox=dict(boxstyle="round,pad=0.2", fc="white", ec="#aab7b8", alpha=0.9))
    for node, (x, y) in pos.items():
        kind = "inlet" if node in inlets else "outlet" if node in outlets else "junction"
        colour = {"inlet": "#1e8449", "outlet": "#7d3c98", "junction": "#566573"}[kind]
        ax.plot(x, y, "o", ms=9 if kind != "junction" else 6, color=colour, zorder=3)
        if kind != "junction" and (labelled is None or kind == "inlet"):
            b = case.boundary_at(node)
            ax.annotate(f"{kind}: {b.kind}", (x, y), textcoords="offset points", xytext=(6, -12), fontsize=7,
                        color=colour)
    ax.set_title(f"{case.name.split('/')[0]}: vessel network, {len(case.network.vessels)} vessels\n"
                 "arrows point from x = 0 to x = L; line width grows with the radius"
                 + ("\nto scale: left to right the path length from the inlet, as network.vtp draws it"
                    if positions is not None else ""), fontsize=9)
    if positions is not None:
        ax.set_aspect("equal", adjustable="datalim")
    ax.set_axis_off()
    fig.tight_layout()
    return _save(fig, path)


def pressure_flow_positions(rec, path: Path, vessels=None) -> Path:
    """Pressure and flow over the last cycle at the inlet, midpoint and outlet of each vessel of `vessels`
    (default: all) in one scenario, one row per vessel."""
    vessels = list(vessels) if vessels is not None else rec.vessel_names
    st = _store_stride(rec)
    fig, axes = _row_axes(len(vessels), 2, width=10.0, row_height=1.9)
    t = rec.t_s[::st]
    for i, name in enumerate(vessels):
        L = rec.case.network.vessel(name).length_cm
        for frac, label in POSITIONS:
            k = rec.nearest_probe(name, frac * L)
            axes[i, 0].plot(t, rec.probe_p[k, ::st] / MMHG_DYN_CM2, label=label)
            axes[i, 1].plot(t, rec.probe_q[k, ::st], label=label)
        axes[i, 0].set_ylabel(f"{name}\np [mmHg]")
        axes[i, 1].set_ylabel(f"q [ml/s]\n(L = {L:.1f} cm)")
        for ax in axes[i]:
            ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t [s] (last cycle)")
    _inner_x_off(axes)
    # one legend for the figure: a legend per row costs more to lay out than the row's lines
    handles, _ = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, ["inlet (x = 0)", "midpoint (probe nearest L/2)", "outlet (x = L)"], loc="upper right",
               ncol=3, fontsize=7.5, frameon=False, bbox_to_anchor=(1 - 0.25 / fig.get_figwidth(),
                                                                   1 - 0.35 / fig.get_figheight()))
    fig.suptitle(f"Pressure and flow along each vessel, scenario {rec.scenario}", fontsize=10,
                 x=0.3, y=1 - 0.25 / fig.get_figheight())
    return _save(fig, path)


def scenario_overlays(records, path: Path, vessels=None) -> Path:
    """Midpoint pressure and flow of each vessel of `vessels` (default: all), one line per scenario."""
    vessels = list(vessels) if vessels is not None else records[0].vessel_names
    colours = _scenario_colours([r.scenario for r in records])
    legend_rows = -(-len(records) // 4)
    # the legend above the axes (in an axes it hides the lines of a one-vessel patient)
    fig, axes = _row_axes(len(vessels), 2, width=10.0, row_height=1.9, top_in=0.7 + 0.17 * legend_rows)
    for rec in records:
        st = _store_stride(rec)
        for i, name in enumerate(vessels):
            k = rec.midpoint(name)
            axes[i, 0].plot(rec.t_s[::st], rec.probe_p[k, ::st] / MMHG_DYN_CM2, color=colours[rec.scenario],
                            label=rec.scenario)
            axes[i, 1].plot(rec.t_s[::st], rec.probe_q[k, ::st], color=colours[rec.scenario], label=rec.scenario)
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
    _inner_x_off(axes)
    fig.suptitle("Midpoint pressure and flow across scenarios", fontsize=10, y=1 - 0.15 / fig.get_figheight())
    return _save(fig, path)


def wave_intensity_grid(records, wia_series: dict, path: Path, vessels=None) -> Path:
    """Separated wave intensity dI/dt^2 at each vessel's midpoint: one row per vessel, the scenarios side by
    side along the row (each over its own last cycle) on one shared intensity scale. `wia_series` maps each
    record's scenario to its analysis table (analysis/tables.py, wia_series). `vessels`: the rows (default:
    every vessel).

    One axes per vessel rather than one per vessel and scenario: a 16-vessel, 5-scenario patient would need
    80 axes, and matplotlib's cost grows with the number of axes (ticks, layout), not with the lines; a
    cohort renders this figure once per patient."""
    vessels = list(vessels) if vessels is not None else records[0].vessel_names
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
    from matplotlib.ticker import MaxNLocator  # deferred: matplotlib only to draw

    local = [v for v in MaxNLocator(nbins=3, steps=[1, 2, 2.5, 5, 10]).tick_values(0.0, period)
             if -1e-9 <= v <= period * (1 + 1e-9)]
    # the axes share x: these ticks and labels stand on the last row, the others get their grid lines
    axes[-1].set_xticks([o + v for o in offsets for v in local], [f"{v:g}" for _ in offsets for v in local])
    for j, rec in enumerate(records):
        axes[0].text(offsets[j] + 0.5 * period, 1.02, rec.scenario, transform=axes[0].get_xaxis_transform(),
                     ha="center", va="bottom", fontsize=8)
    axes[-1].set_xlabel("t [s] within each scenario's last cycle")
    _inner_x_off(axes)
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


def _around_zero(t_s):
    """(t, order): one period's sample times with the last tenth moved before t = 0 (z(t) is periodic, and
    its instantaneous part is a pulse about t = 0), and the order that takes the samples there."""
    period = t_s[-1] + (t_s[1] - t_s[0])
    t = np.where(t_s > 0.9 * period, t_s - period, t_s)
    order = np.argsort(t, kind="stable")
    return t[order], order


def outlet_impedance(impedances, path: Path, *, label_scenarios: bool = False) -> Path:
    """Modulus and phase of outlet input impedances at the period's harmonics (thesis figure 3.4), and the
    impedance in time z(t) (3.23), as analysis/impedance.py's `outlet_impedances` computes them; for a
    structured tree the tree's own Z (markers and solid lines, one colour per outlet) and the rational fit
    the solver applies (dashed, its largest error at harmonics 1-32 in the legend).
    `label_scenarios`: name each outlet's scenario."""
    from matplotlib.lines import Line2D  # deferred: matplotlib, as for every figure here

    fig, (am, ap, az) = plt.subplots(1, 3, figsize=(15, 4.8))
    handles = []
    fit_style = {"ls": (0, (3, 2)), "lw": 1.5, "color": "k", "alpha": 0.6}
    for z in impedances:
        label = f"{z.node}" + (f" ({z.scenario})" if label_scenarios else "")
        marker = "o" if z.z_tree is not None else "s"
        exact = z.z_tree if z.z_tree is not None else z.z_used
        (line,) = am.plot(z.f_hz, np.abs(exact), marker + "-", ms=3, lw=1.2)
        colour = line.get_color()
        ap.plot(z.f_hz, np.degrees(np.angle(exact)), marker + "-", ms=3, lw=1.2, color=colour)
        t, order = _around_zero(z.t_s)
        az.plot(t, (z.zt_tree if z.z_tree is not None else z.zt_used)[order], "-", lw=1.2, color=colour)
        if z.z_tree is not None:
            am.plot(z.f_hz, np.abs(z.z_used), **fit_style)
            ap.plot(z.f_hz, np.degrees(np.angle(z.z_used)), **fit_style)
            az.plot(t, z.zt_used[order], **fit_style)
            label += f": structured tree, fit within {100 * z.fit_error:.2g} %"
        else:
            label += f": {z.kind}"
        handles.append(Line2D([], [], color=colour, marker=marker, ms=3, label=label))
    if any(z.z_tree is not None for z in impedances):
        handles.append(Line2D([], [], label="the tree's rational fit, as the solver applies it", **fit_style))
    am.set_ylabel("|Z| [dyn s/cm⁵]")
    am.set_title("modulus of Z at the harmonics", fontsize=9)
    ap.set_ylabel("phase of Z [degrees]")
    ap.set_title("phase of Z", fontsize=9)
    for ax in (am, ap):
        ax.set_xlabel("frequency [Hz]")
    az.set_xlabel("t [s] (periodic; drawn from -0.1 T to 0.4 T)")
    if impedances:
        period = impedances[0].t_s[-1] + (impedances[0].t_s[1] - impedances[0].t_s[0])
        az.set_xlim(-0.1 * period, 0.4 * period)
    az.set_ylabel("z(t) [dyn s/cm⁵ per s]")
    az.set_title("impedance in time z(t) (3.23), from the harmonics shown", fontsize=9)
    for ax in (am, ap, az):
        ax.grid(alpha=0.3)
    ap.axhline(0.0, color="0.5", lw=0.6)
    az.axhline(0.0, color="0.5", lw=0.6)
    ncol = 1 if len(handles) <= 4 else (2 if len(handles) <= 12 else 3)
    fig.legend(handles=handles, loc="lower center", ncol=ncol, fontsize=8, frameon=False)
    rows = -(-len(handles) // ncol)
    fig.suptitle("Outlet input impedance at the harmonics of the period", fontsize=10)
    fig.tight_layout(rect=(0, min(0.5, (0.16 * rows + 0.1) / fig.get_figheight()), 1, 1))
    return _save(fig, path)


def metrics_vs_area_reduction(metrics, path: Path, vessels=None) -> Path:
    """Mean pressure, mean flow, flow share and pulsatility index against stenosis area reduction, one line
    per vessel of `vessels` (default: all)."""
    if vessels is not None:
        metrics = metrics[metrics["vessel"].isin(list(vessels))]
    panels = (("p_mean_mmHg", "mean pressure [mmHg]"), ("q_mean_ml_s", "mean flow [ml/s]"),
              ("flow_share", "share of total inflow [-]"), ("pulsatility_index", "pulsatility index [-]"))
    fig, axes = plt.subplots(2, 2, figsize=(10, 7))
    names = list(dict.fromkeys(metrics["vessel"]))
    # more than ten vessels (a TopCoW circle, a large network's named vessels): twenty colours, not ten twice
    tab20 = plt.get_cmap("tab20")
    colours = {v: (f"C{i}" if len(names) <= 10 else tab20(i % 20)) for i, v in enumerate(names)}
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


def cohort_distributions(rows, path: Path, *, title: str,
                         metrics=("p_mean_mmHg", "q_mean_ml_s", "pulsatility_index", "flow_share")) -> Path:
    """Distribution of key metrics across patients and scenarios, per label. `rows`: analysis/cohort.py's
    distribution_rows of the patients drawn, with their `patient` (labels in one spelling; a whole-brain
    tree's territories as '<territory> (territory)')."""
    labels = sorted(rows["label"].unique())
    fig, axes = plt.subplots(len(metrics), 1, figsize=(max(8, 0.55 * len(labels) + 2), 2.6 * len(metrics)),
                             squeeze=False)
    key = rows["label"]
    lesion = rows["area_reduction"] > 0
    rng = np.random.default_rng(0)
    for ax, col in zip(axes[:, 0], metrics):
        data = [rows.loc[key == lab, col].dropna().to_numpy() for lab in labels]
        ax.boxplot([d if len(d) else [np.nan] for d in data], tick_labels=labels, showfliers=False)
        for i, lab in enumerate(labels):
            for sel, colour, name in ((~lesion, "#2471a3", "no stenosis"), (lesion, "#c0392b", "with a stenosis")):
                d = rows.loc[(key == lab) & sel, col].dropna().to_numpy()
                ax.plot(i + 1 + 0.1 * rng.standard_normal(len(d)), d, ".", color=colour, alpha=0.7, ms=5,
                        label=name if i == 0 else None)
        ax.set_ylabel(f"{METRIC_DOC[col]}\n[{METRIC_UNITS[col]}]", fontsize=8)
        ax.grid(alpha=0.3, axis="y")
        ax.tick_params(axis="x", labelrotation=45, labelsize=7)
        _readable_range(ax, rows[col].dropna().to_numpy())
    axes[0, 0].legend(fontsize=7, loc="best")
    n = rows["patient"].nunique()
    fig.suptitle(f"{title}: {n} patient{'s' if n != 1 else ''}, every scenario", fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def _readable_range(ax, values) -> None:
    """Values that (nearly) all agree, such as one vessel's flow share of 1 in every scenario, on an axis of
    +-5 % around them: matplotlib would spread their 1e-7 differences over the axis with an offset label
    ('1e-6+1') that reads as nonsense."""
    if not len(values):
        return
    lo, hi = float(np.min(values)), float(np.max(values))
    scale = max(abs(lo), abs(hi))
    if hi - lo <= 1e-3 * scale:
        pad = 0.05 * scale or 1.0
        ax.set_ylim(lo - pad, hi + pad)
    ax.ticklabel_format(axis="y", useOffset=False)


#: markers of a vessel's side in the cohort's band figure
SIDE_MARKERS = {"R": "o", "L": "s", "": "D"}


def cohort_bands(rows, path: Path, *, population: dict, classes, quantities: dict, log_scale=()) -> Path:
    """Each vessel class's values across patients over the population's band: one panel per quantity
    (`quantities`: column -> axis title), the classes of `classes` along x with their band shaded
    (`population`: (class, quantity) -> (low, high)), one dot per patient and vessel (colour: the patient;
    marker: the side; open: an allowance applied, its own band differs). `rows`: analysis/bands.csv rows of
    the patients' control scenarios with their `patient`."""
    present = [c for c in classes if (rows["class"] == c).any()]
    patients = list(dict.fromkeys(rows["patient"]))
    colours = {p: plt.get_cmap("tab10")(i % 10) for i, p in enumerate(patients)}
    fig, axes = plt.subplots(len(quantities), 1, figsize=(max(7.0, 0.9 * len(present) + 2.5), 3.3 * len(quantities)),
                             squeeze=False)
    rng = np.random.default_rng(1)
    for ax, (q, title) in zip(axes[:, 0], quantities.items()):
        for i, cls in enumerate(present):
            band = population.get((cls, q))
            if band is not None:
                ax.bar(i, band[1] - band[0], bottom=band[0], width=0.7, color=BAND_COLOURS["band"], zorder=1)
            else:
                ax.text(i, 0.02, "no band", transform=ax.get_xaxis_transform(), ha="center", fontsize=7, color="0.5")
            mine = rows[(rows["class"] == cls) & (rows["quantity"] == q)]
            for r in mine.itertuples():
                y = abs(r.value) if "magnitude" in r.compared else r.value
                c = colours[r.patient]
                ax.plot(i + 0.12 * rng.standard_normal(), y, SIDE_MARKERS.get(r.side or "", "D"), ms=6, color=c,
                        mfc="white" if r.allowance else c, mew=1.3, zorder=3)
        ax.set_xticks(range(len(present)), present, fontsize=8)
        ax.set_ylabel(title, fontsize=8)
        ax.set_ylim(min(0.0, ax.get_ylim()[0]), 1.08 * ax.get_ylim()[1])
        if q in log_scale:
            ax.set_yscale("symlog", linthresh=1.0, linscale=1.5)
            lo, hi = ax.get_ylim()
            ticks = [t for t in (-2, -1, -0.5, 0, 0.5, 1, 2, 5, 10, 20) if lo <= t <= hi]
            ax.set_yticks(ticks, [f"{t:g}" for t in ticks])
        ax.grid(alpha=0.3, axis="y")
        ax.tick_params(axis="y", labelsize=7.5)
    handles = [plt.Line2D([], [], ls="none", marker="o", color=colours[p], label=p) for p in patients]
    handles += [plt.Line2D([], [], ls="none", marker=m, color="0.3", label=f"side {s or 'none'}")
                for s, m in SIDE_MARKERS.items() if (rows["side"].fillna("") == s).any()]
    handles += [plt.Line2D([], [], ls="none", marker="o", color="0.3", mfc="white", label="allowance applied"),
                plt.Rectangle((0, 0), 1, 1, color=BAND_COLOURS["band"], label="healthy adults' band")]
    legend_in = 0.15 + 0.2 * -(-len(handles) // 4)
    fig.legend(handles=handles, fontsize=7, ncol=min(4, len(handles)), loc="upper center", frameon=False)
    fig.tight_layout(rect=(0, 0, 1, 1 - legend_in / fig.get_figheight()))
    return _save(fig, path)


#: (title, horizontal axis, vertical axis, flip vertical, side marks) of the network map's two views; LPS
#: coordinates (+x patient left, +y posterior, +z superior), radiological convention (patient's right on
#: the viewer's left)
MAP_VIEWS = (("axial (from above)", 0, 1, True, ("R", "L", "anterior", "posterior")),
             ("coronal (from the front)", 0, 2, False, ("R", "L", "superior", "inferior")))


def network_map(lines: dict, radius_mm: dict, p_mean_mmHg: dict, q_mean_ml_s: dict, path: Path, *,
                labelled=(), inlets=(), outlets=(), stenosed=(), merged=None, title: str = "") -> Path:
    """The network drawn from its coordinates: an axial and a coronal projection of every vessel's
    polyline (`lines`: name -> (n, 3) LPS mm), coloured by its mean pressure (top row) and mean flow
    (bottom row, |q| on a log scale: a tree's flows span decades), line width growing with the radius;
    names on the vessels of `labelled` only, in the axial views (the circle lies nearly in an axial
    plane). `inlets`, `outlets`: (x, y, z) points marked; `stenosed`: vessels with a lesion in some
    scenario, ringed; `merged`: name -> polyline of vessels the solver merged into a junction (no values
    of their own), drawn grey."""
    from matplotlib.collections import LineCollection  # deferred: matplotlib only when a figure is drawn
    from matplotlib.colors import LogNorm, Normalize  # deferred: as above

    names = list(lines)
    stenosed = [n for n in stenosed if n in lines]
    merged = merged or {}
    pts = np.concatenate([lines[n] for n in names] + list(merged.values()))
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = 0.04 * float((hi - lo).max() or 1.0)
    spans = [(hi[a] - lo[a] + 2 * pad, hi[b] - lo[b] + 2 * pad) for _, a, b, _, _ in MAP_VIEWS]
    # both views at one scale (mm per inch), so that lengths compare across them; fixed margins in inches
    width_in, left_in, gap_in, bar_in, top_in, row_gap_in, bottom_in = 10.0, 0.75, 0.75, 1.0, 0.55, 0.75, 0.9
    scale = sum(w for w, _ in spans) / (width_in - left_in - gap_in - bar_in)
    row_in = max(h for _, h in spans) / scale
    fh = top_in + 2 * row_in + row_gap_in + bottom_in
    fig = plt.figure(figsize=(width_in, fh))
    lw = {n: 0.5 + 1.3 * float(radius_mm.get(n, 0.5)) for n in names}
    order = np.argsort([lw[n] for n in names], kind="stable")  # thick vessels drawn over thin ones
    p = np.array([p_mean_mmHg.get(n, np.nan) for n in names], float)
    q = np.abs(np.array([q_mean_ml_s.get(n, np.nan) for n in names], float))
    q_pos = q[np.isfinite(q) & (q > 0)]
    # the flow scale starts at the 2nd percentile: a communicating artery with next to no net flow would
    # otherwise spend most of the colours on itself
    q_norm = (LogNorm(max(float(np.percentile(q_pos, 2)), 1e-4 * float(q_pos.max())), float(q_pos.max()))
              if q_pos.size else LogNorm(1e-3, 1.0))
    p_norm = Normalize(np.nanmin(p), np.nanmax(p)) if np.isfinite(p).any() else Normalize(0.0, 1.0)
    for r, (clabel, values, cmap, norm) in enumerate((("mean pressure [mmHg]", p, "viridis", p_norm),
                                                     ("|mean flow| [ml/s]", q, "plasma", q_norm))):
        bottom = (fh - top_in - (r + 1) * row_in - r * row_gap_in) / fh
        x0 = left_in
        for j, (vtitle, a, b, flip, marks) in enumerate(MAP_VIEWS):
            w_in = spans[j][0] / scale
            ax = fig.add_axes((x0 / width_in, bottom, w_in / width_in, row_in / fh))
            x0 += w_in + gap_in
            lc = LineCollection([lines[names[i]][:, [a, b]] for i in order], linewidths=[lw[names[i]] for i in order],
                                cmap=cmap, norm=norm, capstyle="round", joinstyle="round")
            lc.set_array(values[order])
            ax.add_collection(lc)
            if merged:
                ax.add_collection(LineCollection([m[:, [a, b]] for m in merged.values()], colors="#aab7b8",
                                                 linewidths=1.2, label="merged into a junction (no values)"))
            for xyz, style in ((inlets, dict(marker="^", color="#1e8449", ms=7, label="inlet")),
                               (outlets, dict(marker="o", color="#7d3c98", ms=2.5, label="outlet"))):
                if len(xyz):
                    xy = np.asarray(xyz, float)
                    ax.plot(xy[:, a], xy[:, b], ls="none", zorder=3, **style)
            for k, n in enumerate(stenosed):
                m = _polyline_middle(lines[n])
                ax.plot(m[a], m[b], "o", ms=11, mfc="none", mec="#c0392b", mew=1.6, zorder=4,
                        label="stenosed in a scenario" if k == 0 else None)
            if j == 0:
                for n in labelled:
                    if n in lines:
                        m = _polyline_middle(lines[n])
                        ax.text(m[a], m[b], n, fontsize=6.5, ha="center", va="center", zorder=5,
                                bbox=dict(boxstyle="round,pad=0.12", fc="white", ec="none", alpha=0.75))
            ax.set_xlim(lo[a] - pad, hi[a] + pad)
            ax.set_ylim(lo[b] - pad, hi[b] + pad)
            if flip:
                ax.invert_yaxis()
            ax.set_aspect("equal", adjustable="box")
            ax.tick_params(labelsize=7)
            ax.set_xlabel(f"x [mm]   ({marks[0]} ← → {marks[1]})", fontsize=7.5)
            ax.set_ylabel(f"{'y' if b == 1 else 'z'} [mm]   ({marks[2]} ↑)", fontsize=7.5)
            ax.set_title(f"{vtitle}: {clabel.split(' [')[0]}", fontsize=8.5)
        cax = fig.add_axes(((x0 - gap_in + 0.25) / width_in, bottom + 0.1 * row_in / fh, 0.15 / width_in,
                            0.8 * row_in / fh))
        bar = fig.colorbar(lc, cax=cax)
        bar.set_label(clabel, fontsize=7.5)
        if r == 1:  # plain numbers at 1, 2, 5 per decade: 10^x labels with minor ones would run off the figure
            from matplotlib.ticker import FormatStrFormatter, LogLocator, NullFormatter  # deferred: as above

            cax.yaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
            cax.yaxis.set_major_formatter(FormatStrFormatter("%g"))
            cax.yaxis.set_minor_formatter(NullFormatter())
        cax.tick_params(labelsize=7)
        if r == 0:
            handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=7.5, frameon=False)
    fig.suptitle(title or f"Vessel network, {len(names)} vessels", fontsize=10, y=1 - 0.18 / fh)
    return _save(fig, path)


def _polyline_middle(xyz: np.ndarray) -> np.ndarray:
    """The point halfway along a polyline (by arc length)."""
    seg = np.linalg.norm(np.diff(xyz, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] == 0:
        return xyz[0]
    return np.array([np.interp(0.5 * s[-1], s, xyz[:, k]) for k in range(3)])


def territory_summary(shares, vessel_values, path: Path, *, reference: dict, distributions: bool) -> Path:
    """Flow per territory beside the published shares, and (`distributions`) the vessels' mean pressure
    and mean flow per territory.

    shares: rows (scenario, territory, share) of analysis/territories.csv for the scenarios drawn;
    reference: territory -> published share (physiology/population.py TERRITORY_SHARES); vessel_values: rows (territory,
    p_mean_mmHg, q_mean_ml_s) of one scenario, one per vessel (box plots over the vessels)."""
    terr = list(dict.fromkeys(shares["territory"]))
    scen = list(dict.fromkeys(shares["scenario"]))
    n_panels = 3 if distributions else 1
    fig, axes = plt.subplots(1, n_panels, figsize=(4.6 * n_panels if distributions else 7.5, 4.4), squeeze=False)
    ax = axes[0, 0]
    colours = _scenario_colours(scen)
    width = 0.8 / (len(scen) + 1)
    x = np.arange(len(terr))
    for i, sc in enumerate(scen):
        g = shares[shares["scenario"] == sc].set_index("territory")
        ax.bar(x + (i - 0.5 * len(scen)) * width, [100 * float(g.loc[t, "share"]) for t in terr], width,
               color=colours[sc], label=f"model: {sc}")
    ax.bar(x + 0.5 * len(scen) * width, [100 * reference.get(t, np.nan) for t in terr], width, color="white",
           edgecolor="#566573", hatch="///", label="Zarrinkoob et al. 2015")
    ax.set_xticks(x, terr, fontsize=7.5, rotation=30)
    ax.set_ylabel("mean outflow of the territory's outlets\n[% of the total inflow]", fontsize=8)
    ax.set_title("Flow per territory", fontsize=9)
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=6.5)
    if distributions:
        groups = list(dict.fromkeys([t for t in terr if (vessel_values["territory"] == t).any()]))
        data = {t: vessel_values[vessel_values["territory"] == t] for t in groups}
        labels = [f"{t}\n({len(data[t])})" for t in groups]
        rng = np.random.default_rng(0)
        for ax, col, ylabel, log in ((axes[0, 1], "p_mean_mmHg", "mean pressure [mmHg]", False),
                                     (axes[0, 2], "q_mean_ml_s", "|mean flow| [ml/s]", True)):
            vals = [np.abs(data[t][col].to_numpy()) if log else data[t][col].to_numpy() for t in groups]
            ax.boxplot(vals, tick_labels=labels, showfliers=False, widths=0.6)
            for i, v in enumerate(vals):
                ax.plot(i + 1 + 0.08 * rng.standard_normal(len(v)), v, ".", ms=3, alpha=0.5, color="#2471a3")
            if log:
                ax.set_yscale("log")
            ax.set_ylabel(f"{ylabel} (one dot per vessel)", fontsize=8)
            ax.tick_params(axis="x", labelsize=6.5, rotation=30)
            ax.tick_params(axis="y", labelsize=7)
            ax.grid(alpha=0.3, axis="y")
        axes[0, 1].set_title(f"Mean pressure over the vessels ({scen[0]})", fontsize=9)
        axes[0, 2].set_title(f"Mean flow over the vessels ({scen[0]})", fontsize=9)
    fig.tight_layout()
    return _save(fig, path)


#: markers of the scenarios in the band figures: the control first (filled), the others open
BAND_MARKERS = ("o", "s", "^", "D", "v")
BAND_COLOURS = {"inside": "#1f618d", "outside": "#c0392b", "band": "#aed6f1", "population": "#566573"}


def _band_rows(bands):
    """The vessels of a bands table in its order, each with its class, allowance and magnitude flag."""
    first = bands.drop_duplicates("vessel")
    return [(r.vessel, r["class"], r.allowance, "magnitude" in r.compared)
            for _, r in first.iterrows()]


def band_check(bands, path: Path, *, scenarios, population: dict, quantities: dict, log_scale=()) -> Path:
    """Each vessel's value over its band, one row per vessel: per quantity a panel (`quantities`: column ->
    axis title, e.g. q_mean_ml_s -> 'mean flow [ml/s]'); the band it is checked against shaded, the class's
    population band outlined where an allowance changed it; one marker per scenario of `scenarios` (the
    control first, filled), red where outside. `bands`: analysis/bands.csv rows; `population`: (class,
    quantity) -> (low, high); `log_scale`: the quantities drawn linear to 1 and logarithmic beyond."""
    rows = _band_rows(bands)
    n = len(rows)
    fig, axes = plt.subplots(1, len(quantities), figsize=(11.0, 1.5 + 0.42 * n), squeeze=False,
                             sharey=True, gridspec_kw=dict(wspace=0.08))
    for ax, (q, title) in zip(axes[0], quantities.items()):
        sub = bands[bands["quantity"] == q]
        for i, (vessel, cls, allowance, magnitude) in enumerate(rows):
            y = n - 1 - i
            mine = sub[sub["vessel"] == vessel]
            if mine.empty:
                ax.text(0.01, y, "no band", transform=ax.get_yaxis_transform(), fontsize=7, color="0.5",
                        va="center")
                continue
            lo, hi = float(mine["band_low"].iloc[0]), float(mine["band_high"].iloc[0])
            ax.barh(y, hi - lo, left=lo, height=0.6, color=BAND_COLOURS["band"], zorder=1)
            pop = population.get((cls, q))
            if pop is not None and not np.allclose(pop, (lo, hi)):
                ax.barh(y, pop[1] - pop[0], left=pop[0], height=0.6, fill=False, ls="--", lw=0.8,
                        edgecolor=BAND_COLOURS["population"], zorder=2)
            for k, sc in enumerate(scenarios):
                r = mine[mine["scenario"] == sc]
                if r.empty:
                    continue
                value = float(r["value"].iloc[0])
                x = abs(value) if magnitude and q.startswith("q_") else value
                bad = str(r["inside"].iloc[0]) == "False"
                colour = BAND_COLOURS["outside" if bad else "inside"]
                ax.plot(x, y + 0.12 * (k - 0.5 * (len(scenarios) - 1)), BAND_MARKERS[k % len(BAND_MARKERS)],
                        ms=6.5 if k == 0 else 5.5, color=colour, mfc=colour if k == 0 else "white", mew=1.3, zorder=3)
        ax.set_xlabel(title, fontsize=8.5)
        ax.set_xlim(left=min(0.0, ax.get_xlim()[0]))
        if q in log_scale:  # linear to 1, logarithmic beyond: an AComm's 0.3 and an ICA's 10 ml/s both readable
            ax.set_xscale("symlog", linthresh=1.0, linscale=1.5)
            lo, hi = ax.get_xlim()
            ticks = [t for t in (-5, -2, -1, -0.5, 0, 0.5, 1, 2, 5, 10, 20, 50) if lo <= t <= hi]
            ax.set_xticks(ticks, [f"{t:g}" for t in ticks])
        ax.axvline(0.0, color="0.6", lw=0.6)
        ax.grid(alpha=0.3, axis="x")
        ax.tick_params(labelsize=7.5)
    labels = [(f"{v} (|q|)" if m else v) if v == c else f"{v} ({c}{', |q|' if m else ''})" for v, c, _, m in rows]
    labels = [lab + (f"\n{_short_allowance(a)}" if a else "") for lab, (_, _, a, _) in zip(labels, rows)]
    axes[0, 0].set_yticks(range(n - 1, -1, -1), labels, fontsize=7.5)
    axes[0, 0].set_ylim(-0.7, n - 0.3)
    handles = [plt.Line2D([], [], ls="none", marker=BAND_MARKERS[k % len(BAND_MARKERS)], color="#1f618d",
                          mfc="#1f618d" if k == 0 else "white", label=sc + (" (control)" if k == 0 else ""))
               for k, sc in enumerate(scenarios)]
    handles.append(plt.Rectangle((0, 0), 1, 1, color=BAND_COLOURS["band"], label="band checked against"))
    if any(a for _, _, a, _ in rows):
        handles.append(plt.Rectangle((0, 0), 1, 1, fill=False, ls="--", edgecolor=BAND_COLOURS["population"],
                                     label="population band, before the allowance"))
    if (bands["inside"].astype(str) == "False").any():
        handles.append(plt.Line2D([], [], ls="none", marker="o", color=BAND_COLOURS["outside"],
                                  label="outside its band"))
    fig.legend(handles=handles, loc="upper center", ncol=min(4, len(handles)), fontsize=7.5, frameon=False)
    legend_rows = -(-len(handles) // 4)
    fig.subplots_adjust(left=0.22, right=0.98, bottom=0.9 / fig.get_figheight(),
                        top=1 - (0.25 + 0.22 * legend_rows) / fig.get_figheight())
    return _save(fig, path)


def _short_allowance(text: str) -> str:
    """An allowance's text without its parenthesised details, for a figure's row label."""
    return "; ".join(part.split(" (")[0] for part in text.split("; "))
