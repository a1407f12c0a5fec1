"""``cadon-viz report``: one markdown report from the results folders of the eval commands.

Every eval command writes its outputs and ``command.txt`` (its exact command
line) into its ``--out`` folder. The report copies each figure next to
``report.md``, renders tables from the metrics, and quotes every command, so
each figure and number in it can be reproduced by the command beside it.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from cadon_viz.data.files import atomic_write_text


def _command(folder: Path) -> str:
    path = folder / "command.txt"
    return path.read_text().strip() if path.is_file() else "(command not recorded)"


def _figure(src: Path, out_dir: Path, name: str) -> str:
    dst = out_dir / name
    if src.resolve() != dst.resolve():
        shutil.copyfile(src, dst)
    return f"![{name}]({name})"


def _interval(m: dict, key: str, digits: int = 3) -> str:
    lo, hi = m.get("ci95", {}).get(key, (None, None))
    value = f"{m[key]:.{digits}f}"
    return value if lo is None else f"{value} [{lo:.{digits}f}, {hi:.{digits}f}]"


def _correspondence(folder: Path, out_dir: Path, tag: str) -> list[str]:
    metrics = json.loads((folder / "metrics.json").read_text())
    paired = metrics.pop("paired", {})
    lines = [f"```bash\n{_command(folder)}\n```", ""]
    if (folder / "cdf.png").is_file():
        lines += [_figure(folder / "cdf.png", out_dir, f"{tag}_cdf.png"), ""]
    if any("ci95" in m for per in metrics.values() for m in per.values()):
        lines += ["Brackets: 95% bootstrap intervals resampling the query keypoints (each with "
                  "all its pairs).", ""]
    for kind, per_method in metrics.items():
        lines += [f"**{kind.replace('_', '-')} targets**", "",
                  "| method | pairs | <0.01 | <0.02 | <0.05 | <0.10 | median | AUC@0.10 | "
                  "median 3D (mm) |",
                  "|---|---|---|---|---|---|---|---|---|"]
        ranked = sorted(per_method.items(), key=lambda kv: -kv[1]["auc_0.10"])
        for name, m in ranked:
            mm = m.get("median_3d_m", float("nan")) * 1000
            lines.append(
                f"| {name} | {m['pairs']} | {m['under_0.01']:.3f} | {m['under_0.02']:.3f} | "
                f"{_interval(m, 'under_0.05')} | {m['under_0.10']:.3f} | "
                f"{_interval(m, 'median', 4)} | {_interval(m, 'auc_0.10')} | {mm:.1f} |"
            )
        lines.append("")
    for kind, table in paired.items():
        lines += [f"**paired differences, {kind.replace('_', '-')} targets** (same pairs, "
                  "95% bootstrap interval)", "",
                  "| difference | <0.05 | median | AUC@0.10 |", "|---|---|---|---|"]
        for label, d in table.items():
            cells = [f"{d[k]['difference']:+.3f} [{d[k]['low']:+.3f}, {d[k]['high']:+.3f}]"
                     for k in ("under_0.05", "median", "auc_0.10")]
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
        lines.append("")
    return lines + _measures(metrics, paired, folder, out_dir, tag)


_MEASURE_COLUMNS = (("false_positives", "mean", "false positives, image: mean", 4),
                    ("false_positives_masked", "mean", "false positives, object pixels: mean", 4),
                    ("true_match_distance", "mean", "true-match distance: mean", 3),
                    ("error_3d_cm", "median", "3D error (cm): median", 1),
                    ("error_3d_cm", "mean", "3D error (cm): mean", 1))


def _with_interval(m: dict, stat: str, digits: int) -> str:
    lo, hi = m["ci95"][stat]
    return f"{m[stat]:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def _measures(metrics: dict, paired: dict, folder: Path, out_dir: Path, tag: str) -> list[str]:
    """DON's measures (``cadon_viz.eval.measure_stats``): their CDF figures and a table per
    target kind, then their paired differences; nothing for metrics written without them."""
    if not any("false_positives" in m for per in metrics.values() for m in per.values()):
        return []
    from cadon_viz.eval.measure_stats import MEASURES

    lines = ["DON's measures (docs/keypoints.md): per pair, the share of the target's pixels (or "
             "of its object pixels) at least as close to the query as the true match, the "
             "descriptor distance to the true match, and the 3D error of the best match; 95% "
             "bootstrap intervals as above.", ""]
    for key in MEASURES:
        if (folder / f"cdf_{key}.png").is_file():
            lines += [_figure(folder / f"cdf_{key}.png", out_dir, f"{tag}_cdf_{key}.png"), ""]
    head = "| method | " + " | ".join(c[2] for c in _MEASURE_COLUMNS) + " |"
    for kind, per_method in metrics.items():
        rows = [(name, m) for name, m in per_method.items() if "false_positives" in m]
        if not rows:
            continue
        lines += [f"**DON's measures, {kind.replace('_', '-')} targets**", "", head,
                  "|---" * (len(_MEASURE_COLUMNS) + 1) + "|"]
        lines += [f"| {name} | " + " | ".join(_with_interval(m[k], stat, d)
                                              for k, stat, _, d in _MEASURE_COLUMNS) + " |"
                  for name, m in rows]
        lines.append("")
    for kind, table in paired.items():
        rows = [(label, d) for label, d in table.items() if "false_positives_mean" in d]
        if not rows:
            continue
        lines += [f"**DON's measures, paired differences, {kind.replace('_', '-')} targets** "
                  "(same pairs, 95% bootstrap interval)", "",
                  head.replace("| method |", "| difference |"),
                  "|---" * (len(_MEASURE_COLUMNS) + 1) + "|"]
        for label, d in rows:
            cells = [f"{d[f'{k}_{stat}']['difference']:+.{n}f} [{d[f'{k}_{stat}']['low']:+.{n}f}"
                     f", {d[f'{k}_{stat}']['high']:+.{n}f}]" for k, stat, _, n in _MEASURE_COLUMNS]
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
        lines.append("")
    return lines


def _quoted(title: str, folder: Path, *body: str | Path) -> list[str]:
    """A section: its title, the command recorded in ``folder``, then each body part (a
    markdown file's text, or a line as it is)."""
    lines = [f"## {title}", "", f"```bash\n{_command(folder)}\n```", ""]
    for part in body:
        text = part.read_text().strip() if isinstance(part, Path) else part
        lines += [text, ""]
    return lines


def _graph(path: Path) -> list[str]:
    from cadon_viz.graph.diagnostics import markdown_rows
    from cadon_viz.graph.store import load_graph

    graph = load_graph(path)
    lines = [f"`{path.name}`: {len(graph.names)} training sequences, featuriser "
             f"`{graph.featuriser or 'unknown'}`, config `{graph.config_json()}`.", "",
             "| figure | value |", "|---|---|", *markdown_rows(graph.diagnostics or {})]
    return [*lines, ""]


def build_report(results: Path, out: Path, title: str = "cadon-viz results") -> Path:
    """Writes ``out`` (report.md) from every results folder under ``results``.

    Folders are recognised by content: ``metrics.json`` + ``cdf.png`` (correspondence),
    ``seeds.md`` (spread over training seeds, ``scripts/seed_table.py --out``),
    ``landing.md`` (where clicks land, ``cadon-viz eval landing``), ``graph.npz`` (the
    similarity graph's diagnostics), ``table.md`` (classification), ``tsne_all.png``
    (TSNE). ``results/notes.md``, if present, is included first (setting, scale,
    discussion).
    """
    out_dir = out.parent
    out_dir.mkdir(parents=True, exist_ok=True)
    lines = [f"# {title}", ""]
    notes = results / "notes.md"
    if notes.is_file():
        lines += [notes.read_text().strip(), ""]
    folders = sorted(p for p in results.rglob("*") if p.is_dir()) or [results]
    found = 0
    for folder in [results, *folders]:
        tag = "_".join(folder.relative_to(results).parts) or "results"
        if (folder / "metrics.json").is_file() and (folder / "cdf.png").is_file():
            lines += [f"## Correspondence: {tag}", "", *_correspondence(folder, out_dir, tag)]
            found += 1
        if (folder / "seeds.md").is_file():
            lines += _quoted(f"Over training seeds: {tag}", folder, folder / "seeds.md")
            found += 1
        if (folder / "landing.md").is_file():
            figure = ([_figure(folder / "landing.png", out_dir, f"{tag}_landing.png")]
                      if (folder / "landing.png").is_file() else [])
            lines += _quoted(f"Where clicks land: {tag}", folder, *figure, folder / "landing.md")
            found += 1
        if (folder / "graph.npz").is_file():
            lines += [f"## Similarity graph: {tag}", "", *_graph(folder / "graph.npz")]
            found += 1
        if (folder / "table.md").is_file():
            lines += _quoted(f"Classification: {tag}", folder, folder / "table.md")
            found += 1
        if (folder / "tsne_all.png").is_file():
            lines += _quoted(f"TSNE: {tag}", folder,
                             _figure(folder / "tsne_all.png", out_dir, f"{tag}_tsne.png"))
            found += 1
    if not found:
        raise FileNotFoundError(f"{results}: no results folders (run the `cadon-viz eval` "
                                "commands with --out under it first)")
    atomic_write_text(out, "\n".join(lines).rstrip() + "\n")
    return out
