"""The clutter comparison as one markdown page: correspondence and landing figures per object
set, over seeds, with DON as the paper trains it as the baseline and the issue's targets.

    .venv/bin/python scripts/clutter_report.py --sets cans-books=results/clutter_cb \
        ycb=results/clutter_ycb --out docs/results/clutter.md

Each set folder is the OUT of ``scripts/clutter_protocol.sh``: ``seedN/correspondence/
metrics.json`` and ``seedN/landing/landing.json`` per seed, ``seeds/seeds.json`` when there
are several seeds. ``--baseline NAME=seeds.json,landing.json`` adds a model's figures from
another protocol's files (the same benchmark and clicks; not paired). The last line printed
is JSON.
"""

from __future__ import annotations

import json
from pathlib import Path

import tyro

from cadon_viz.eval.intervals import seed_spread, seed_t_interval

NAMES = {"don-d16": "DON (paper's training)", "don-soft-d16": "DON+Soft (paper's training)",
         "don-clutter-d16": "DON + clutter recipe",
         "don-soft-clutter-d16": "DON+Soft + clutter recipe"}
PAIRED = ("don-soft-clutter-d16 - don-clutter-d16", "don-d16 - don-clutter-d16")
"""The pairings reported, each also with the same query setting on both sides (the clutter
scale and the object context: ``A@clutter2+context - B@clutter2+context``)."""


def reported(label: str) -> bool:
    """Whether ``label`` is one of :data:`PAIRED`, alone or with one setting on both sides."""
    model, _, reference = label.partition(" - ")
    for pair in PAIRED:
        base_model, _, base_reference = pair.partition(" - ")
        if model.startswith(base_model) and reference.startswith(base_reference):
            setting = model[len(base_model):]
            if setting == reference[len(base_reference):] and (not setting or setting[0] in "@+"):
                return True
    return False


def spread(values: list[float]) -> dict:
    """Mean, standard deviation, min and max over seeds and a 95 % t-interval of the mean."""
    out: dict = seed_spread(values)
    interval = seed_t_interval(values)
    if interval is not None:
        out["t95"] = list(interval)
    return out


def seed_folders(folder: Path) -> list[Path]:
    return sorted(p for p in folder.glob("seed*") if p.name[4:].isdigit())


def collect(folder: Path) -> dict:
    """Per figure, model and target kind: the values over seeds."""
    out: dict = {"under_0.05": {}, "paired": {}, "landing": {}, "seeds": []}
    for seed in seed_folders(folder):
        metrics_path = seed / "correspondence" / "metrics.json"
        if not metrics_path.is_file():
            continue
        out["seeds"].append(int(seed.name[4:]))
        metrics = json.loads(metrics_path.read_text())
        for kind in ("single_object", "multi_object"):
            for name, m in metrics.get(kind, {}).items():
                out["under_0.05"].setdefault(name, {}).setdefault(kind, []).append(
                    m["under_0.05"])
            for label, d in metrics.get("paired", {}).get(kind, {}).items():
                out["paired"].setdefault(label, {}).setdefault(kind, []).append(
                    d["under_0.05"]["difference"])
        landing_path = seed / "landing" / "landing.json"
        if landing_path.is_file():
            landing = json.loads(landing_path.read_text())
            for name, m in landing["models"].items():
                for key in ("category", "background", "other_category"):
                    out["landing"].setdefault(name, {}).setdefault(key, []).append(m[key])
            for split in ("depth_foreground", "object_pixels"):
                rows = landing.get("splits", {}).get(split, {}).get("models", {})
                for name, m in rows.items():
                    out["landing"].setdefault(name, {}).setdefault(split, []).append(
                        m["category"])
    return out


def baseline(seeds_json: Path, landing_json: Path, name: str) -> dict:
    """A model's figures from another protocol's seed table and landing file."""
    table = json.loads(seeds_json.read_text())
    runs = {kind: table[kind][name]["under_0.05"] for kind in ("single_object", "multi_object")}
    landing = json.loads(landing_json.read_text())["models"].get(name, {})
    return {"under_0.05": {kind: spread_from(r) for kind, r in runs.items()},
            "landing": {k: {"mean": landing[k], "std": 0.0, "runs": 1}
                        for k in ("category", "background", "other_category") if k in landing}}


def spread_from(summary: dict) -> dict:
    return {"mean": summary["mean"], "std": summary["std"], "runs": summary["runs"]}


def fmt(s: dict | None) -> str:
    if not s:
        return "-"
    text = f"{s['mean']:.3f} +- {s['std']:.3f} ({s['runs']})"
    if "t95" in s and s.get("paired"):
        text += f" [{s['t95'][0]:+.3f}, {s['t95'][1]:+.3f}]"
    return text


def section(set_name: str, data: dict, extra: dict) -> tuple[list[str], dict]:
    """The markdown rows of one object set and its summary figures."""
    summary: dict = {"seeds": data["seeds"], "models": {}, "paired": {}}
    for name, kinds in data["under_0.05"].items():
        summary["models"][name] = {k: spread(v) for k, v in kinds.items()}
        summary["models"][name]["landing"] = {
            k: spread(v) for k, v in data["landing"].get(name, {}).items()}
    for name, fig in extra.items():
        summary["models"].setdefault(f"{name} (committed)", {**fig["under_0.05"],
                                                             "landing": fig["landing"]})
    for label, kinds in data["paired"].items():
        if reported(label):
            summary["paired"][label] = {k: {**spread(v), "paired": True}
                                        for k, v in kinds.items()}
    lines = [f"### {set_name} (seeds {', '.join(map(str, data['seeds']))})", "",
             "| model | single-object < 0.05 | multi-object < 0.05 | multi / single | "
             "clicks on the clicked category | on the background | on the other category | "
             "on the category, search above the table (depth) | on the category, search on "
             "object pixels (truth) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for name, m in summary["models"].items():
        single, multi = m.get("single_object"), m.get("multi_object")
        ratio = multi["mean"] / single["mean"] if single and multi and single["mean"] else None
        land = m.get("landing", {})
        label = NAMES.get(name, NAMES.get(name.replace(" (committed)", ""), name))
        if name.endswith("(committed)"):
            label += ", committed figures"
        lines.append(f"| {label} | {fmt(single)} | {fmt(multi)} | "
                     f"{'-' if ratio is None else f'{ratio:.2f}'} | {fmt(land.get('category'))} | "
                     f"{fmt(land.get('background'))} | {fmt(land.get('other_category'))} | "
                     f"{fmt(land.get('depth_foreground'))} | {fmt(land.get('object_pixels'))} |")
    lines += ["", "| paired difference (same pairs), < 0.05 | single-object | multi-object |",
              "|---|---|---|"]
    for label, kinds in summary["paired"].items():
        lines.append(f"| {label} | {fmt(kinds.get('single_object'))} | "
                     f"{fmt(kinds.get('multi_object'))} |")
    return lines + [""], summary


def main(sets: tuple[str, ...], out: Path = Path("docs/results/clutter.md"),
         baselines: tuple[str, ...] = (), title: str = "Clutter") -> None:
    """Writes ``out`` from the sets' protocol folders; ``NAME=FOLDER`` each.

    Args:
        sets: ``NAME=FOLDER`` per object set.
        out: The markdown page.
        baselines: ``SET:MODEL=SEEDS_JSON,LANDING_JSON`` committed figures of another
            protocol for the same set.
        title: The page's title.
    """
    extras: dict = {}
    for item in baselines:
        key, files = item.split("=", 1)
        set_name, model = key.split(":", 1)
        seeds_json, landing_json = files.split(",")
        extras.setdefault(set_name, {})[model] = baseline(Path(seeds_json), Path(landing_json),
                                                          model)
    lines, summary = [f"# {title}", ""], {}
    for item in sets:
        name, folder = item.split("=", 1)
        rows, summary[name] = section(name, collect(Path(folder)), extras.get(name, {}))
        lines += rows
    out.parent.mkdir(parents=True, exist_ok=True)
    body = "\n".join(lines) + "\n"
    marker = "<!-- generated tables end -->"
    if out.is_file() and marker in out.read_text():  # keep the hand-written notes below
        body += marker + out.read_text().split(marker, 1)[1]
    else:
        body += marker + "\n"
    out.write_text(body)
    print(body)
    print(json.dumps(summary))


if __name__ == "__main__":
    tyro.cli(main)
