"""``latest.md`` and its plots from the results of one ``python -m bench`` run."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from generator.contract.files import atomic_path, atomic_write_text

TITLES = {
    "ratios": "Headline: speedups, the analogues of the paper's Table I columns 11 and 8",
    "pytorch": "1. PyTorch baseline (measured, per update)",
    "accelerator": "2. The accelerator, projected from cosimulation-measured cycles",
    "software": "3. This project's software paths (measured)",
    "cosim": "3b. Cosimulation throughput and builds (measured)",
    "scaling": "5. Scaling (cycle model and measured golden-model time)",
    "training": "4. Training to the first successful checkpoint",
}
ORDER = ("ratios", "pytorch", "accelerator", "software", "cosim", "training", "scaling")
SKIP_COND = {"what", "of", "link"}


def _thread_caveat(rows: list[dict[str, Any]]) -> list[str]:
    """A warning when the multi-threaded PyTorch timings are slower than one thread: on a
    2-core machine shared with other jobs their ratios say nothing about PyTorch."""
    grad = {r["conditions"].get("threads"): r["value"] for r in rows
            if r["name"] == "pytorch gradient" and r["conditions"].get("dtype") == "float32"}
    slow = [t for t, v in grad.items() if t != 1 and 1 in grad and v > grad[1]]
    if not slow:
        return []
    return [f"**Caveat:** PyTorch with {', '.join(map(str, sorted(slow)))} threads was slower "
            f"than with 1 thread in this run (machine load), so its rows below are distorted; "
            "quote the 1-thread rows.", ""]

def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        a = abs(v)
        if a == 0:
            return "0"
        if a >= 1000:
            return f"{v:,.0f}"
        if a >= 100:
            return f"{v:.0f}"
        if a >= 10:
            return f"{v:.1f}"
        if a >= 1:
            return f"{v:.2f}"
        return f"{v:.3g}"
    return str(v)


def _cond(c: dict[str, Any]) -> str:
    return "; ".join(f"{k} {_fmt(v)}" for k, v in c.items() if k not in SKIP_COND)


def _spread(r: dict[str, Any]) -> str:
    s = r.get("stats")
    if not s:
        return ""
    return f"IQR {_fmt(s['q1'])}-{_fmt(s['q3'])}, n={s['n']}"


def _common(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Conditions every row of a table shares (stated once above it)."""
    if len(rows) < 2:
        return {}
    first = rows[0]["conditions"]
    return {k: v for k, v in first.items() if k not in SKIP_COND
            and all(k in r["conditions"] and r["conditions"][k] == v for r in rows[1:])}


def _table(rows: list[dict[str, Any]]) -> list[str]:
    common = _common(rows)
    out = [f"Conditions of every row: {_cond(common)}.", ""] if common else []
    out += ["| quantity | value | unit | kind | spread | conditions | how |",
            "|---|---|---|---|---|---|---|"]
    for r in rows:
        how = r["conditions"].get("what") or r["conditions"].get("of") or r.get("note", "")
        if "link" in r["conditions"] and "what" not in r["conditions"]:
            how = r["conditions"]["link"]
        own = {k: v for k, v in r["conditions"].items() if k not in common}
        out.append(f"| {r['name']} | {_fmt(r['value'])} | {r['unit']} | {r['kind']} | "
                   f"{_spread(r)} | {_cond(own)} | {how} |")
    return out


def _training_table(tr: dict[str, Any]) -> list[str]:
    c = tr["conditions"]
    out = [f"Task {c['task']}, design {c['design']}, at most {c['max_episodes']} episodes, a "
           f"checkpoint every {c['checkpoint_every']} episodes evaluated on {c['eval_starts']} "
           f"seeded starts, solved at >= {c['solved_rate']:.0%}; PyTorch: "
           f"{c['torch_dtype']}, {c['torch_threads']} thread. Wall-clock = training time to "
           "the first successful checkpoint (demonstrations, episodes, updates; evaluations "
           "excluded), measured.", "",
           "| backend | seed | solved | episodes to first successful checkpoint | "
           "wall-clock to it (s) | episodes trained | training time (s) | updates per training s | "
           "checkpoint success rates (%) |", "|---|---|---|---|---|---|---|---|---|"]
    for r in tr["runs"]:
        rates = ", ".join(f"{100 * p['success_rate']:.0f}" for p in r["checkpoints"])
        out.append(f"| {r['backend']} | {r['seed']} | {_fmt(r['solved'])} | "
                   f"{_fmt(r['episodes_to_solve'])} | {_fmt(r['wall_s_to_solve'])} | "
                   f"{r['episodes_trained']} | {_fmt(r['train_s'])} | "
                   f"{_fmt(r['updates_per_s'])} | {rates} |")
    out += ["", "| backend | seeds | solved | median episodes (solved seeds) | median "
            "wall-clock to solve (s) | median updates per training s (env included) |",
            "|---|---|---|---|---|---|"]
    for b, s in tr["summary"].items():
        out.append(f"| {b} | {', '.join(map(str, s['seeds']))} | {s['solved']}/"
                   f"{len(s['seeds'])} | {_fmt(s['episodes_median'])} | "
                   f"{_fmt(s['wall_s_median'])} | {_fmt(s['updates_per_s_median'])} |")
    return out


def _scaling_tables(sc: dict[str, Any]) -> list[str]:
    out = ["| hidden | multipliers | multiplications/job | compute cycles (model) | ideal "
           "cycles | compute/ideal | job cycles | golden job (us, measured) | PyTorch "
           "gradient (us, measured) |", "|---|---|---|---|---|---|---|---|---|"]
    for p in sc["hidden"]:
        tg = p.get("torch_gradient_s")
        out.append(f"| {p['hidden']} | {p['multipliers']} | {p['multiplications_per_job']} | "
                   f"{p['compute_cycles']} | {_fmt(p['ideal_cycles'])} | "
                   f"{_fmt(p['ratio_to_ideal'])} | {p['job_cycles']} | "
                   f"{_fmt(p['golden_s']['median'] * 1e6)} | "
                   f"{_fmt(tg['median'] * 1e6) if tg else '-'} |")
    out += ["", "| K | multipliers | compute cycles (model) | ideal cycles | compute/ideal |",
            "|---|---|---|---|---|"]
    for p in sc["k"]:
        out.append(f"| {p['k']} | {p['multipliers']} | {p['compute_cycles']} | "
                   f"{_fmt(p['ideal_cycles'])} | {_fmt(p['ratio_to_ideal'])} |")
    return out


def _plots(res: dict[str, Any], out: Path) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    made = []
    sc = res.get("scaling")
    if sc:
        fig, ax = plt.subplots(1, 3, figsize=(13, 3.8))
        h = [p["hidden"] for p in sc["hidden"]]
        ax[0].plot(h, [p["compute_cycles"] for p in sc["hidden"]], "o-", label="compute")
        ax[0].plot(h, [p["ideal_cycles"] for p in sc["hidden"]], "s--", label="ideal")
        ax[0].set(xscale="log", yscale="log", xlabel="hidden units", ylabel="cycles / job",
                  title=f"cycles vs hidden (K={sc['base']['k']})")
        ax0b = ax[0].twinx()
        ax0b.plot(h, [p["multipliers"] for p in sc["hidden"]], "^:", color="C2")
        ax0b.set(yscale="log", ylabel="multipliers (green)")
        ax[0].legend(fontsize=8)
        ax[1].plot(h, [p["golden_s"]["median"] * 1e6 for p in sc["hidden"]], "o-",
                   label="golden job (measured)")
        if all("torch_gradient_s" in p for p in sc["hidden"]):
            ax[1].plot(h, [p["torch_gradient_s"]["median"] * 1e6 for p in sc["hidden"]],
                       "s-", label="PyTorch gradient, 1 thread")
        mhz = sc["base"]["clock_mhz"]
        ax[1].plot(h, [p["compute_cycles"] / mhz for p in sc["hidden"]], "^--",
                   label=f"projected compute @ {mhz:g} MHz")
        ax[1].set(xscale="log", yscale="log", xlabel="hidden units", ylabel="us / job",
                  title="time per gradient job")
        ax[1].legend(fontsize=8)
        k = [p["k"] for p in sc["k"]]
        ax[2].plot(k, [p["compute_cycles"] for p in sc["k"]], "o-", label="compute cycles")
        ax[2].plot(k, [p["ideal_cycles"] for p in sc["k"]], "s--", label="ideal cycles")
        ax2b = ax[2].twinx()
        ax2b.plot(k, [p["multipliers"] for p in sc["k"]], "^:", color="C2")
        ax2b.set(yscale="log", ylabel="multipliers (green)")
        ax[2].set(xscale="log", yscale="log", xlabel="K",
                  title=f"{sc['base']['design']} design vs K")
        ax[2].legend(fontsize=8)
        from matplotlib.ticker import NullFormatter

        for a, ticks in ((ax[0], h), (ax[1], h), (ax[2], k)):
            a.set_xticks(ticks, [str(t) for t in ticks], fontsize=7)
            a.xaxis.set_minor_formatter(NullFormatter())
        fig.tight_layout()
        with atomic_path(out / "scaling.png") as tmp:
            fig.savefig(tmp, dpi=90)
        plt.close(fig)
        made.append("scaling.png")
    bars = [r for r in res["rows"] if r["unit"] == "us" and r["kind"] != "skipped"
            and r["section"] in ("pytorch", "software", "accelerator")
            and "host link transfer" not in r["name"] and "reused" not in r["name"]]
    if bars:
        fig, ax = plt.subplots(figsize=(9, 0.32 * len(bars) + 1.2))
        labels, vals, colors = [], [], []
        for r in bars:
            c = r["conditions"]
            extra = f", {c['threads']} thr, {c['dtype']}" if "threads" in c and "dtype" in c \
                else ""
            labels.append(r["name"] + extra)
            vals.append(r["value"])
            colors.append({"measured": "C0", "projected": "C1", "model": "C2"}[r["kind"]])
        ax.barh(range(len(vals)), vals, color=colors)
        ax.set_yticks(range(len(vals)), labels, fontsize=8)
        ax.invert_yaxis()
        ax.set(xscale="log", xlabel="us per update / job (blue measured, orange projected, "
               "green ideal)")
        fig.tight_layout()
        with atomic_path(out / "per_update.png") as tmp:
            fig.savefig(tmp, dpi=90)
        plt.close(fig)
        made.append("per_update.png")
    tr = res.get("training")
    if tr and tr["runs"]:
        fig, ax = plt.subplots(1, 2, figsize=(9, 3.2))
        names = list(tr["summary"])
        for i, b in enumerate(names):
            rs = [r for r in tr["runs"] if r["backend"] == b]
            for r in rs:
                solved = r["solved"]
                x = i + 0.08 * (r["seed"] - 1)
                ax[0].plot(x, r["wall_s_to_solve"] if solved else r["train_s"],
                           "o" if solved else "x", color=f"C{i}")
                ax[1].plot(x, r["episodes_to_solve"] if solved else r["episodes_trained"],
                           "o" if solved else "x", color=f"C{i}")
        for a, lab in zip(ax, ("wall-clock to solve (s)", "episodes to solve"), strict=True):
            a.set_xticks(range(len(names)), names)
            a.set_ylabel(lab)
            a.set_ylim(bottom=0)
        ax[0].set_title("o solved, x not solved (total)", fontsize=9)
        fig.tight_layout()
        with atomic_path(out / "training.png") as tmp:
            fig.savefig(tmp, dpi=90)
        plt.close(fig)
        made.append("training.png")
    return made


def write_report(res: dict[str, Any], out: Path) -> Path:
    meta = res["meta"]
    plots = _plots(res, out)
    lines = ["# pechain benchmarks", "",
             "Generated by `python -m bench`" + (" --quick (a smoke run: tiny design, few "
                                                 "repeats; not for quoting)" if meta["quick"]
                                                 else " (full run)") +
             f" on {meta['date']}, commit {meta['git_commit']}, in {meta['total_s']} s. "
             "See [docs/benchmarks.md](../../docs/benchmarks.md) for what each number is.", "",
             f"Machine: {meta['cpu']}, {meta['cpus']} CPUs (shared, noisy: load average "
             f"{meta['load_start']} at the start, {meta['load_end']} at the end); Python "
             f"{meta['python']}, numpy {meta['numpy']}, torch {meta['torch']}, "
             f"{meta['verilator']}, {meta['icarus']}.", "",
             "Kinds: **measured** = timed here (median over repeats, IQR = quartiles); "
             "**cosim** = clock cycles counted by the cocotb cosimulation of the generated "
             "RTL; **projected** = cosim cycles at the config's clock, or bytes at a stated "
             "link bandwidth; **model** = cycle model / plan; **ratio** = quotient of the "
             "rows named in *how*; **skipped** = not run here, with the reason.", ""]
    by_section: dict[str, list[dict[str, Any]]] = {}
    for r in res["rows"]:
        by_section.setdefault(r["section"], []).append(r)
    for sec in ORDER:
        if sec not in by_section and sec not in res:
            continue
        lines += [f"## {TITLES[sec]}", ""]
        if sec == "ratios":
            lines += ["The paper (PyTorch 2.0, 8 threads on a 4-core i7-6700, vs the Stratix-V "
                      "at 200 MHz over PCIe): 28-38x for the gradient computation alone "
                      "(col. 11), 14-16x for the whole training (col. 8). Here: PyTorch "
                      "measured on this machine, the accelerator projected from the "
                      "cosimulation.", ""]
            lines += _thread_caveat(res["rows"])
        if sec == "training" and "training" in res:
            lines += _training_table(res["training"]) + [""]
            if "training.png" in plots:
                lines += ["![training](training.png)", ""]
            continue
        if sec == "scaling" and "scaling" in res:
            b = res["scaling"]["base"]
            lines += [f"Base design {b['design']} (actor {b['actor']}, critic {b['critic']}, "
                      f"batch {b['batch']}, K={b['k']}), both hidden layers set to the width; "
                      "the K sweep is the base design. Cycles and multipliers from the plan "
                      "and cycle model (equal to the cosimulated RTL wherever tested).", ""]
            lines += _scaling_tables(res["scaling"]) + [""]
            if "scaling.png" in plots:
                lines += ["![scaling](scaling.png)", ""]
            continue
        lines += _table(by_section.get(sec, [])) + [""]
        if sec == "accelerator" and "per_update.png" in plots:
            lines += ["![per update](per_update.png)", ""]
    path = out / "latest.md"
    atomic_write_text(path, "\n".join(lines) + "\n")

    return path
