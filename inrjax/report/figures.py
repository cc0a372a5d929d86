"""The report's interactive figures (plotly): trajectory and force, the 3D meshes coloured by their
distance to the truth, the slice viewer, the loss curves. Each takes what a run's files hold
(:class:`~inrjax.report.run_files.RunFiles`) and returns a ``plotly.graph_objects.Figure``.
"""

from __future__ import annotations

import numpy as np
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from inrjax.metrics.surface import point_to_mesh_distance

COLOURS = {"truth": "#2ca02c", "inr": "#d62728", "compounding": "#1f77b4"}
NAMES = {"truth": "truth", "inr": "INR", "compounding": "compounding"}
# Meshes are decimated to at most this many faces for display only (the scored meshes stay as written).
DISPLAY_FACES = 30_000
# The slice viewer shows at most this many slices along the sweep.
MAX_SLICES = 40


def trajectory_figure(selection: dict[str, np.ndarray]) -> go.Figure:
    """Paper Fig. 5: the probe's AP height (trajectory z, mm) over time with the training frames marked,
    and the contact force (N) beneath it where recorded."""
    t = selection["timestamps"] - selection["timestamps"][0]
    z = selection["trajectory"][:, 2]
    kept = selection["train_mask"].astype(bool)
    has_force = "force" in selection
    fig = make_subplots(rows=2 if has_force else 1, cols=1, shared_xaxes=True, vertical_spacing=0.08)
    fig.add_trace(go.Scatter(x=t, y=z, mode="lines", name="probe AP height", line=dict(color="#555")), 1, 1)
    fig.add_trace(go.Scatter(x=t[kept], y=z[kept], mode="markers", name="training frames",
                             marker=dict(color=COLOURS["inr"], size=5)), 1, 1)
    fig.update_yaxes(title_text="AP height (mm)", row=1, col=1)
    if has_force:
        fig.add_trace(go.Scatter(x=t, y=selection["force"], mode="lines", name="contact force",
                                 line=dict(color=COLOURS["compounding"])), 2, 1)
        fig.update_yaxes(title_text="force (N)", row=2, col=1)
    fig.update_xaxes(title_text="time (s)", row=2 if has_force else 1, col=1)
    fig.update_layout(height=480, margin=dict(l=60, r=20, t=30, b=40))
    return fig


def display_mesh(tm, max_faces: int = DISPLAY_FACES):
    """``tm`` decimated to at most ``max_faces`` (pymeshlab's quadric edge collapse) for display;
    unchanged where pymeshlab is absent or the mesh is small enough."""
    if len(tm.faces) <= max_faces:
        return tm
    try:
        import pymeshlab
        import trimesh
    except ImportError:
        return tm
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(np.asarray(tm.vertices, np.float64), np.asarray(tm.faces, np.int32)))
    ms.meshing_decimation_quadric_edge_collapse(targetfacenum=max_faces, preservenormal=True)
    m = ms.current_mesh()
    return trimesh.Trimesh(m.vertex_matrix(), m.face_matrix(), process=False)


def mesh_figure(meshes: dict) -> tuple[go.Figure, dict[str, float]]:
    """The meshes in 3D (mm), INR and compounding coloured by each vertex's distance to the truth (mm,
    one colour bar), the truth in green; buttons toggle each and set the opacity. Returns the figure and
    each mesh's displayed face count."""
    shown = {k: display_mesh(tm) for k, tm in meshes.items()}
    truth = meshes.get("truth")
    dists = {k: point_to_mesh_distance(np.asarray(tm.vertices), truth) for k, tm in shown.items()
             if truth is not None and k != "truth"}
    cmax = float(max([np.percentile(d, 99) for d in dists.values()] or [1.0]))
    fig = go.Figure()
    for k, tm in shown.items():
        v, f = np.round(np.asarray(tm.vertices), 2), np.asarray(tm.faces)
        common = dict(x=v[:, 0], y=v[:, 1], z=v[:, 2], i=f[:, 0], j=f[:, 1], k=f[:, 2], name=NAMES[k],
                      showlegend=True, opacity=0.5 if k == "truth" else 1.0, flatshading=False)
        if k in dists:
            fig.add_trace(go.Mesh3d(**common, intensity=np.round(dists[k], 3), colorscale="Viridis", cmin=0.0,
                                    cmax=cmax, showscale=k == "inr" or "inr" not in dists,
                                    colorbar=dict(title=dict(text="distance to truth (mm)"))))
        else:
            fig.add_trace(go.Mesh3d(**common, color=COLOURS[k]))
    n = len(shown)
    names = list(shown)
    buttons = [dict(label="all", method="restyle", args=[{"visible": [True] * n}])]
    buttons += [dict(label=f"{NAMES[k]} only", method="restyle",
                     args=[{"visible": [j == i for j in range(n)]}]) for i, k in enumerate(names)]
    opacity = [dict(label=f"opacity {a:g}", method="restyle", args=[{"opacity": [a] * n}]) for a in (1.0, 0.6, 0.3)]
    fig.update_layout(
        height=620, margin=dict(l=0, r=0, t=40, b=0), legend=dict(x=0, y=1),
        scene=dict(xaxis_title="x (mm)", yaxis_title="y (mm)", zaxis_title="z (mm)", aspectmode="data"),
        updatemenus=[dict(type="buttons", direction="right", x=0.0, y=1.08, xanchor="left", buttons=buttons),
                     dict(type="buttons", direction="right", x=0.0, y=0.0, xanchor="left", yanchor="bottom", buttons=opacity)])
    return fig, {k: len(tm.faces) for k, tm in shown.items()}


def sweep_axis(fields: dict[str, np.ndarray], selection: dict[str, np.ndarray] | None) -> int:
    """The grid axis the sweep runs along: the largest excursion of the probe's trajectory or of the frames'
    centres, else (a run written before 2026-12-24 from a recording) the grid's longest axis."""
    for key in ("trajectory", "frame_centres_mm"):
        if selection is not None and key in selection:
            return int(np.argmax(np.ptp(selection[key], axis=0)))
    return int(np.argmax(np.asarray(fields["inr"].shape[1:]) * fields["spacing_mm"]))


def _isolines(vol2d: np.ndarray, xs: np.ndarray, ys: np.ndarray) -> tuple[list, list]:
    """The 0.5 isolines of ``vol2d [len(xs), len(ys)]`` (scikit-image's marching squares) as one polyline,
    mm, pieces separated by None (plotly's gap)."""
    from skimage.measure import find_contours

    px, py = [], []
    for c in find_contours(vol2d, 0.5):
        px += list(np.round(np.interp(c[:, 0], np.arange(len(xs)), xs), 2)) + [None]
        py += list(np.round(np.interp(c[:, 1], np.arange(len(ys)), ys), 2)) + [None]
    return px, py


def slice_figure(fields: dict[str, np.ndarray], selection: dict[str, np.ndarray] | None,
                 labels: bool = True) -> go.Figure:
    """Slices across the sweep through the intensity and the INR's label probability, with the 0.5 contours
    of the truth, the INR and compounding on both; a slider walks along the sweep. Images are sent as
    grey levels 0-255 (a byte's precision is all a screen shows) and contours as polylines. Without
    ``labels`` (a recording without masks) the intensity alone."""
    axis = sweep_axis(fields, selection)
    inr = np.moveaxis(fields["inr"][0], axis, 0)
    vols = {k: np.moveaxis(fields[k], axis, 0) for k in ("truth", "compounding") if k in fields}
    vols["inr"] = inr
    intensity = np.moveaxis(fields["intensity"], axis, 0) if "intensity" in fields else None
    if not labels:
        if intensity is None:
            raise ValueError("no intensity volume in fields.npz (written by runs since 2026-12-24) and no labels")
        vols = {}
    sp = np.delete(np.asarray(fields["spacing_mm"], float), axis)
    org = np.delete(np.asarray(fields["origin_mm"], float), axis)
    n = inr.shape[0]
    idx = np.unique(np.linspace(0, n - 1, min(n, MAX_SLICES)).round().astype(int))
    panels = [("intensity", intensity)] if intensity is not None else []
    panels += [("label probability (INR)", inr)] if labels else []
    fig = make_subplots(rows=1, cols=len(panels), subplot_titles=[p for p, _ in panels], horizontal_spacing=0.08)
    h, w = inr.shape[1:]  # the slice's first axis runs across the picture, its second up it
    xs, ys = org[0] + sp[0] * np.arange(h), org[1] + sp[1] * np.arange(w)
    per_step = []
    for i in idx:
        traces = []
        for c, (_, vol) in enumerate(panels, start=1):
            grey = np.clip(np.rint(vol[i].T * 255), 0, 255).astype(np.uint8)
            traces.append((go.Heatmap(z=grey, x=np.round(xs, 2), y=np.round(ys, 2), colorscale="Gray", zmin=0,
                                      zmax=255, showscale=False, visible=False, hoverinfo="skip"), c))
            for k in ("truth", "inr", "compounding"):
                if k not in vols:
                    continue
                px, py = _isolines(vols[k][i], xs, ys)
                traces.append((go.Scatter(x=px, y=py, mode="lines", line=dict(color=COLOURS[k], width=2),
                                          name=NAMES[k], showlegend=bool(c == 1 and i == idx[0]), visible=False,
                                          hoverinfo="skip"), c))
        per_step.append(len(traces))
        for tr, c in traces:
            fig.add_trace(tr, 1, c)
    total = sum(per_step)
    starts = np.concatenate([[0], np.cumsum(per_step)])
    steps = []
    for s, i in enumerate(idx):
        vis = [bool(starts[s] <= t < starts[s + 1]) for t in range(total)]
        steps.append(dict(method="restyle", args=[{"visible": vis}],
                          label=f"{fields['origin_mm'][axis] + i * fields['spacing_mm'][axis]:.0f}"))
    mid = len(idx) // 2
    for t in range(starts[mid], starts[mid + 1]):
        fig.data[t].visible = True
    fig.update_layout(height=520, margin=dict(l=50, r=20, t=40, b=40),
                      sliders=[dict(active=mid, steps=steps, currentvalue=dict(prefix=f"{'xyz'[axis]} (mm): "),
                                    pad=dict(t=40))])
    for c in range(1, len(panels) + 1):
        fig.update_yaxes(scaleanchor=f"x{'' if c == 1 else c}", row=1, col=c)
    return fig


def loss_figure(history: list[dict], kept_step: int | None) -> go.Figure:
    """The loss per chunk, total and per head (intensity MSE, label cross-entropy), log scale, with the
    kept step marked."""
    steps = [h["step"] for h in history]
    fig = go.Figure()
    for key, name in (("loss", "total"), ("mse", "intensity (MSE)"), ("ce", "label (cross-entropy)")):
        if all(key in h for h in history) and any(h[key] > 0 for h in history):  # no masks: no label loss
            fig.add_trace(go.Scatter(x=steps, y=[h[key] for h in history], mode="lines+markers", name=name))
    if kept_step is not None:
        fig.add_vline(x=kept_step, line_dash="dash", annotation_text="kept", line_color="#888")
    fig.update_layout(height=380, yaxis_type="log", xaxis_title="step", yaxis_title="loss",
                      margin=dict(l=60, r=20, t=30, b=40))
    return fig
