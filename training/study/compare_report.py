"""Reading and reporting a ``swimenv compare`` result (:mod:`training.study.compare`).

:func:`aspect_ratio_blocks` / :func:`aspect_ratio_block` read ``compare.json`` in its
per-AR layout and the former single-AR one; :func:`print_result` prints the tables and
:func:`plot_result` draws ``compare.png``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from training.common.io import atomic_savefig
from training.common.tables import add_row, new_table, print_tables

__all__ = [
    "DEFAULT_SET",
    "ar_key",
    "aspect_ratio_block",
    "aspect_ratio_blocks",
    "plot_result",
    "print_result",
]

#: The set whose surrogate fills a sequence's unprefixed ``surrogate_*`` keys.
DEFAULT_SET = "numerical"


# ------------------------------------------------------------------------- reading
def ar_key(aspect_ratio: float) -> str:
    """Key of an aspect ratio in ``result["aspect_ratios"]``: ``f"{AR:g}"`` ("2", "10")."""
    return f"{float(aspect_ratio):g}"


def aspect_ratio_blocks(result: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """The per-AR blocks of a compare result, keyed ``f"{AR:g}"``.

    Reads the per-AR layout (``result["aspect_ratios"]``) and the former single-AR one
    (``aspect_ratio``, ``grid``, ``sequences``, ... at the top level), which it returns as
    one block.
    """
    if "aspect_ratios" in result:
        return result["aspect_ratios"]
    return {ar_key(result["aspect_ratio"]): result}


def aspect_ratio_block(result: dict[str, Any], aspect_ratio: float) -> dict[str, Any]:
    """The block of one aspect ratio (either layout); KeyError naming those present."""
    blocks = aspect_ratio_blocks(result)
    try:
        return blocks[ar_key(aspect_ratio)]
    except KeyError:
        raise KeyError(
            f"no AR {aspect_ratio:g} in the compare result (has {list(blocks)})"
        ) from None


# ------------------------------------------------------------------------- reporting
def _grid_table(block: dict[str, Any], sets: list[str], li: float) -> Any:
    columns = ["f [Hz]", "A*", "BEM U [m/s]", "BEM P [mW]", "cycles"]
    for name in sets:
        columns += [f"{name} dU", f"{name} dP"]
    t = new_table(f"surrogate vs BEM at cruise (AR {block['aspect_ratio']:g}, Li {li:g}; "
                  "errors = BEM/law - 1)", columns)  # fmt: skip
    for r in block["grid"]:
        cells = [
            f"{r['frequency']:g}", f"{r['amplitude']:g}", f"{r['bem_speed']:.4f}",
            f"{1e3 * r['bem_power']:.3f}", f"{r['cycles']}{'' if r['converged'] else '*'}",
        ]  # fmt: skip
        for name in sets:
            cells += [
                f"{r[f'law_{name}_speed_error']:+.1%}",
                f"{r[f'law_{name}_power_error']:+.1%}",
            ]
        add_row(t, *cells)
    return t


def _summary_table(result: dict[str, Any]) -> Any:
    t = new_table(
        "law errors per AR and coefficient set (grid: |BEM/law - 1|; sequences: RMS of "
        "BEM/surrogate - 1)",
        ("AR", "set", "mean |dU|", "max |dU|", "mean |dP|", "max |dP|", "seq RMS dU",
         "seq RMS dP", "BEM/sur time"),
    )  # fmt: skip
    for block in aspect_ratio_blocks(result).values():
        seq = block.get("sequence_rms_error", {})
        ratio = block.get("bem_over_surrogate_time")
        for name in result.get("sequence_sets", result["coefficient_sets"]):
            mean, peak = block["mean_abs_error"].get(name), block["max_abs_error"].get(name)
            rms = seq.get(name)
            grid = [f"{d[q]:.1%}" if d else "-" for q in ("speed", "power") for d in (mean, peak)]
            add_row(
                t, f"{block['aspect_ratio']:g}", name, *grid,
                f"{rms['speed']:.2%}" if rms else "-", f"{rms['power']:.2%}" if rms else "-",
                f"{ratio:.3g}" if ratio else "-",
            )  # fmt: skip
    return t


def print_result(result: dict[str, Any]) -> None:
    """Print the per-AR grid tables and the per-set summary (powers in mW)."""
    sets = result["coefficient_sets"]
    tables = [
        _grid_table(b, sets, result["lighthill"]) for b in aspect_ratio_blocks(result).values()
    ]
    tables.append(_summary_table(result))
    print_tables(tables, 140)  # 3 sets x (dU, dP) columns in the grid tables


def _plot_grid(ax: Any, block: dict[str, Any], sets: list[str]) -> None:
    labels = [f"{r['frequency']:g} Hz, {r['amplitude']:g}" for r in block["grid"]]
    x = np.arange(len(labels))
    width = 0.8 / max(2 * len(sets), 1)
    for i, name in enumerate(sets):
        for j, q in enumerate(("speed", "power")):
            vals = [100 * r[f"law_{name}_{q}_error"] for r in block["grid"]]
            ax.bar(x + (2 * i + j) * width, vals, width, label=f"{name} {q}",
                   color=f"C{i}", alpha=1.0 if q == "speed" else 0.5)  # fmt: skip
    ax.axhline(0, color="k", lw=0.8)
    ax.set_xticks(x + 0.4 - width / 2, labels, rotation=30, fontsize=7)
    ax.set(ylabel="BEM / law - 1 [%]",
           title=f"AR {block['aspect_ratio']:g}: law errors per gait")  # fmt: skip
    ax.margins(y=0.3)  # room for the legend above the bars
    ax.legend(fontsize=6, ncol=len(sets), loc="upper center")


def _plot_sequence(ax: Any, name: str, seq: dict[str, Any], ar: float) -> None:
    n = np.arange(1, len(seq["bem_speed"]) + 1)
    ax.plot(n, seq["bem_speed"], "k-", label="BEM")
    surrogates = seq.get("surrogates") or {DEFAULT_SET: seq}
    for i, (set_name, sur) in enumerate(surrogates.items()):
        ax.plot(n, sur["surrogate_speed"], f"C{i}--", label=f"surrogate ({set_name})")
    ax.set(xlabel="cycle", ylabel="cycle-mean U [m/s]", title=f"AR {ar:g}: {name}")
    ax.legend(fontsize=6)


def plot_result(result: dict[str, Any], path: Path) -> Path:
    """Draw ``compare.png``: per AR the law errors per gait and the sequence traces."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    blocks = list(aspect_ratio_blocks(result).values())
    n_seq = max(len(b["sequences"]) for b in blocks)
    fig = Figure(figsize=(5 * (1 + n_seq), 3.6 * len(blocks)), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    axes = np.atleast_2d(fig.subplots(len(blocks), 1 + n_seq, squeeze=False))
    for row, block in zip(axes, blocks, strict=True):
        _plot_grid(row[0], block, result["coefficient_sets"])
        for ax, (name, seq) in zip(row[1:], block["sequences"].items(), strict=False):
            _plot_sequence(ax, name, seq, block["aspect_ratio"])
    atomic_savefig(fig, path)
    return path
