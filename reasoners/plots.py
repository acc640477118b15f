"""PNG figures of evaluation results (matplotlib, Agg backend, imported only when a plot is made).

- ``known_k.png``: known-k MRR against k for every reasoner (paper Fig. 6).
- ``per_role_mrr.png``: heatmap of MRR per reasoner (rows) and target role (columns).
- ``attention_<reasoner>.png``: a reasoner's mean attention of the query position over the known
  roles, per target role (paper Fig. 5; reasoners with ``attention()``, i.e. LINK-AE).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .evaluation.tables import EvaluationResults      # the fields the plots read (a Protocol)


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def plot_known_k(res: "EvaluationResults", path: str | Path) -> Path | None:
    """MRR (%) against k, one line per reasoner, with ± std over seeds as a band."""
    ok = [r for r in res.reasoners if r.ok and "known-k" in r.runs[0].tasks]
    if not ok:
        return None
    plt = _pyplot()
    ks = sorted({int(k) for s in res.splits for k in s.get("known_k_samples", {})})
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for r in ok:
        stats = np.array([r.k_metric(k) for k in ks], dtype=np.float64) * 100
        line, = ax.plot(ks, stats[:, 0], marker="o", ms=3, label=r.name)
        if len(res.seeds) > 1:
            ax.fill_between(ks, stats[:, 0] - stats[:, 1], stats[:, 0] + stats[:, 1], color=line.get_color(), alpha=0.15)
    ax.set_xlabel("number of known pairs k")
    ax.set_ylabel("MRR (%)")
    n = [int(round(np.mean([sp.get("known_k_samples", {}).get(k, 0) for sp in res.splits]))) for k in ks]
    ax.set_xticks(ks, [f"{k}\nn={c}" if c < max(n) else str(k) for k, c in zip(ks, n)], fontsize=8)
    ax.set_title(f"known-k on {res.dataset['name']} ({len(res.seeds)} seed{'s' if len(res.seeds) > 1 else ''})")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path, plt)


def plot_role_heatmap(res: "EvaluationResults", path: str | Path, task: str | None = None) -> Path | None:
    """Heatmap of per-role MRR (%), reasoner x role, values written in the cells."""
    task = task or next((t for t in res.tasks if t != "object-search"), None)
    ok = [r for r in res.reasoners if task and r.ok and task in r.runs[0].tasks]
    if not ok:
        return None
    roles = [n for n in res.dataset.get("role_names", [])
             if any(n in run.tasks[task].per_role for r in ok for run in r.runs)]
    data = np.array([[r.role_metric(task, role)[0] * 100 for role in roles] for r in ok])
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(max(6, 0.6 * len(roles) + 2), 0.5 * len(ok) + 1.8))
    im = ax.imshow(data, cmap="viridis", vmin=0, vmax=100, aspect="auto")
    ax.set_xticks(range(len(roles)), roles, rotation=60, ha="right", fontsize=8)
    ax.set_yticks(range(len(ok)), [r.name for r in ok], fontsize=8)
    for i in range(len(ok)):
        for j in range(len(roles)):
            if np.isfinite(data[i, j]):
                ax.text(j, i, f"{data[i, j]:.0f}", ha="center", va="center", fontsize=7,
                        color="white" if data[i, j] < 60 else "black")
    fig.colorbar(im, ax=ax, label="MRR (%)")
    ax.set_title(f"{task}: MRR per target role")
    return _save(fig, path, plt)


def plot_attention(res: "EvaluationResults", name: str, path: str | Path) -> Path | None:
    """Target role (rows) x known role (columns) attention, averaged over seeds."""
    r = res.get(name)
    mats = [run.attention for run in r.runs if run.attention and "matrix" in run.attention]
    if not mats:
        return None
    targets, known = mats[0]["target_roles"], mats[0]["known_roles"]
    data = np.mean([np.asarray(m["matrix"]) for m in mats if m["target_roles"] == targets], axis=0)
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(0.45 * len(known) + 3, 0.4 * len(targets) + 2))
    im = ax.imshow(data, cmap="magma", aspect="auto")
    ax.set_xticks(range(len(known)), known, rotation=60, ha="right", fontsize=8)
    ax.set_yticks(range(len(targets)), targets, fontsize=8)
    ax.set_xlabel("known role")
    ax.set_ylabel("query (target) role")
    fig.colorbar(im, ax=ax, label="mean attention")
    ax.set_title(f"{name}: attention of the query position over known roles")
    return _save(fig, path, plt)


def write_plots(res: "EvaluationResults", folder: str | Path) -> list[Path]:
    """Every figure the results allow; returns the files written."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    out = [plot_known_k(res, folder / "known_k.png"), plot_role_heatmap(res, folder / "per_role_mrr.png")]
    for r in res.reasoners:
        if r.ok and any(run.attention and "matrix" in run.attention for run in r.runs):
            out.append(plot_attention(res, r.name, folder / f"attention_{r.name}.png"))
    return [p for p in out if p is not None]


def _save(fig, path: str | Path, plt) -> Path:
    path = Path(path)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
