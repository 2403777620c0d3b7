"""PNG figures (matplotlib with the Agg backend; imported only when a figure is made)."""

from __future__ import annotations

from pathlib import Path


def pyplot():
    try:
        import matplotlib
    except ImportError as exc:  # pragma: no cover - matplotlib is a listed extra
        from lieavg.runtime.errors import UsageError

        raise UsageError("figures need matplotlib: pip install matplotlib") from exc
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    import io

    from lieavg.runtime.rundir import write_atomic

    buf = io.BytesIO()  # no fixed temporary name in the output folder
    fig.savefig(buf, format="png", dpi=110)
    write_atomic(path, buf.getvalue())
    return path


def order_study(result: dict, path: Path) -> Path:
    plt = pyplot()
    all_rows = result["orders"]
    rows = [r for r in all_rows if not r.get("eps_order", 0)]
    orders = [r["order"] for r in rows]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    ax = axes[0]
    ax.semilogy(orders, [r["area_factor_error"] for r in rows], "o-", label="A_eff^(N)(J)")
    ax.axhline(result["baseline_eq34"]["area_factor_error"], color="k", ls="--",
               label="Eq. 34 at <Phibar>")  # fmt: skip
    ax.set_xlabel("averaging order N")
    ax.set_ylabel("mean |A_eff - A_eff*|")
    ax.set_title(f"area factor, alpha = {result['alpha_deg']:g} deg")
    ax.legend()
    ax = axes[1]
    resonant = [ic["j"] for ic in result.get("initial_conditions", []) if ic.get("resonance")]
    suffix = "_nonresonant" if resonant else ""  # the k:1 resonances shown apart (dashed grey)
    for key, label in (("max_da", "max |da|"), ("max_de", "max |de|"),
                       ("max_dgamma", "max |dgamma| [rad]")):  # fmt: skip
        (line,) = ax.semilogy(orders, [r[key + suffix] for r in rows], "o-", label=label)
        ax.axhline(result["baseline"][key + suffix], color=line.get_color(), ls=":", lw=1)
        for k, marker in ((1, "s--"), (2, "^-."), (3, "v:"), (4, "d:")):
            slow = [r for r in all_rows if r.get("eps_order", 0) == k]
            if slow:  # the slow-rate corrections to eps order k, in the same colour
                ax.semilogy([r["order"] for r in slow], [r[key + suffix] for r in slow], marker,
                            color=line.get_color(), lw=1,
                            label=f"{label}, K={k}" if key == "max_de" else None)  # fmt: skip
        if resonant:
            top = max(all_rows, key=lambda r: r.get("eps_order", 0)).get("eps_order", 0)
            worst = [r for r in all_rows if r.get("eps_order", 0) == top]
            shown = "with the k:1 resonant runs" if key == "max_de" else None
            ax.semilogy([r["order"] for r in worst], [r[key] for r in worst], "x--", color="0.6",
                        lw=0.8, label=shown)  # fmt: skip
    ax.set_xlabel("averaging order N")
    ax.set_ylabel("averaged vs full on Sigma")
    title = "dotted: Eq. 38 with A_eff* (paper)"
    if resonant:
        title += f"; resonant j = {', '.join(map(str, resonant))} apart"
    ax.set_title(title, fontsize=9 if resonant else None)
    ax.legend(fontsize=8)
    fig.tight_layout()
    out = save(fig, path)
    plt.close(fig)
    return out
