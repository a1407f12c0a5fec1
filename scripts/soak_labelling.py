"""Soak of the labelling server: labels survive kills and a full disk.

Two headless chromium clients label the `tiny` simulated dataset through `cadon-label
serve` (real clicks: place, move, import simulation labels, accept), each on its own
objects. Every ``--restart-every`` seconds the server is killed with SIGKILL (right after a
click that is not waited for, so some kills land mid-save) and started again. The labelling
folder is a small tmpfs; once, early in the run, it is filled up for ``--full-for``
seconds and then freed. At the end ``cadon-label export`` must hold every label the page
acknowledged as saved ("Saved #n: ..."), at the acknowledged position (or, where a later
click's outcome is unknown because the server was killed, at that click's position).

All traffic is to 127.0.0.1: the server binds it, and chromium sends any other host to a
dead proxy on 127.0.0.1 (loopback bypasses proxies). Every loop and wait is bounded. The
last line printed is a JSON summary; the exit status is 0 when every check passed.

Run as root (for the tmpfs mount; without it the full-disk phase is skipped and the
summary says so)::

    .venv/bin/python scripts/soak_labelling.py --minutes 20
"""

from __future__ import annotations

import argparse
import errno
import hashlib
import json
import random
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

SCHEMA = ROOT / "labelling" / "schemas" / "shipped.yaml"
ANNOTATOR = "soak"
SAVED_PLACE = r"Saved #(\d+): (?:placed|moved) (\S+) of #(\d+) at \((-?[\d.]+), (-?[\d.]+)\)"
SAVED_ANY = r"Saved #(\d+): ([^\n]*)"
NOT_SAVED = "NOT saved"


# ---------------------------------------------------------------------- the plan


@dataclass(frozen=True)
class Task:
    """One object of one image that a client labels, keypoint by keypoint."""

    scene: str
    frame: int
    image: str  # the Image dropdown's title
    object_id: int
    object: str  # the Object dropdown's title
    names: tuple[str, ...]
    sims: frozenset[str]  # names with a simulation label (what Import proposes)


def plan(dataset: Path, clients: int = 2) -> list[list[Task]]:
    """Each client's tasks: the objects of every offered image, dealt out in turn."""
    from cadon_viz.data import Dataset
    from cadon_viz.label.frame import labelable_objects, object_title
    from cadon_viz.label.progress import offered_scenes
    from cadon_viz.label.schema import load_schema
    from cadon_viz.label.simulation import sim_labels
    from cadon_viz.viz.cache import frame_label

    ds, schema = Dataset.open(dataset), load_schema(SCHEMA)
    tasks: list[list[Task]] = [[] for _ in range(clients)]
    turn = 0
    for kind in ("multi_object", "single_object"):
        for scene in offered_scenes(ds, kind):  # what the tool offers
            for index in scene.indices:
                mask = scene.frame(index).instance_mask()
                sims = sim_labels(scene, index, schema)
                for obj in labelable_objects(scene, schema, mask):
                    names = schema.category(obj.category).keypoints
                    have = frozenset(k.name for k in sims if k.object_id == obj.instance_id)
                    tasks[turn % clients].append(Task(
                        scene.name, index, frame_label((scene.name, index)), obj.instance_id,
                        object_title(obj), tuple(names), have))
                    turn += 1
    return tasks


def position(key: tuple, round_: int, width: int = 64, height: int = 48) -> tuple[float, float]:
    """A pixel for ``key`` in ``round_``, the same for every retry of that round."""
    digest = hashlib.sha256(repr((key, round_)).encode()).digest()
    u = 4 + digest[0] / 255 * (width - 9)
    v = 4 + digest[1] / 255 * (height - 9)
    return round(u, 1), round(v, 1)


# ---------------------------------------------------------------------- what happened


@dataclass
class Op:
    """One edit a client asked for, and what the page said."""

    kind: str  # place | accept
    value: tuple[float, float] | None  # place: acknowledged, else intended; accept: None
    outcome: str  # saved | refused | unknown


@dataclass
class Ledger:
    """Every attempted edit per key, imports, and counters for the summary."""

    ops: dict[tuple, list[Op]] = field(default_factory=dict)
    imported: dict[tuple[str, int], set[tuple]] = field(default_factory=dict)
    counts: dict[str, int] = field(default_factory=dict)

    def add(self, key: tuple, op: Op) -> None:
        self.ops.setdefault(key, []).append(op)
        self.count(f"{op.kind}_{op.outcome}")

    def count(self, what: str, n: int = 1) -> None:
        self.counts[what] = self.counts.get(what, 0) + n

    def attempted(self, key: tuple, kind: str) -> bool:
        return any(op.kind == kind for op in self.ops.get(key, []))

    def acknowledged(self, key: tuple) -> bool:
        return any(op.outcome == "saved" for op in self.ops.get(key, []))


def expected(ops: list[Op], sim: tuple[float, float] | None
             ) -> list[tuple[tuple[float, float], float]] | None:
    """Where the export may hold a key: (position, tolerance) pairs; None when nothing
    was acknowledged (the key is then not checked)."""
    last = max((i for i, op in enumerate(ops) if op.outcome == "saved"), default=None)
    if last is None:
        return None
    op = ops[last]
    at = op.value if op.kind == "place" else sim
    allowed = [(at, 0.06)] if at is not None else []
    for later in ops[last + 1:]:
        if later.outcome == "unknown" and later.kind == "place" and later.value is not None:
            allowed.append((later.value, 0.6))  # intended: the click's aim, not the reply
    return allowed


def check(ledger: Ledger, exported: dict[tuple, tuple[float, float]],
          sims: dict[tuple, tuple[float, float]]) -> dict:
    """Compares the export with what the pages acknowledged."""
    missing, moved, refused_saved, checked = [], [], 0, 0
    for key, ops in sorted(ledger.ops.items()):
        allowed = expected(ops, sims.get(key))
        if allowed is None:
            got = exported.get(key)
            refused = [op.value for op in ops if op.outcome == "refused" and op.value]
            if got is not None and any(_near(got, r, 0.06) for r in refused):
                refused_saved += 1
            continue
        checked += 1
        got = exported.get(key)
        if got is None:
            missing.append(list(key))
        elif allowed and not any(_near(got, at, tol) for at, tol in allowed):
            moved.append({"key": list(key), "export": got, "allowed": [a for a, _ in allowed]})
    lost_imports = sorted({k for keys in ledger.imported.values() for k in keys} - set(exported))
    return {"keys_checked": checked, "missing": missing[:20], "n_missing": len(missing),
            "wrong_position": moved[:20], "n_wrong_position": len(moved),
            "refused_but_saved": refused_saved, "imported_missing": len(lost_imports)}


def _near(a, b, tol: float) -> bool:
    return abs(a[0] - b[0]) <= tol and abs(a[1] - b[1]) <= tol


# ---------------------------------------------------------------------- the disk


def mount_tmpfs(folder: Path, size: str) -> str | None:
    """Mounts a tmpfs on ``folder``; returns why not (None when mounted)."""
    folder.mkdir(parents=True, exist_ok=True)
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(folder)],
                          capture_output=True, text=True)
    return None if done.returncode == 0 else (done.stderr.strip() or f"mount {done.returncode}")


def unmount(folder: Path) -> None:
    if subprocess.run(["umount", str(folder)], capture_output=True).returncode:
        subprocess.run(["umount", "-l", str(folder)], capture_output=True)


def fill(disk: Path) -> Path:
    """Writes ``disk/filler`` until the disk is full (bounded); delete it to free it."""
    filler = disk / "filler"
    with open(filler, "wb", buffering=0) as f:
        for _ in range(1_000_000):
            try:
                f.write(b"\0" * 4096)
            except OSError as e:
                if e.errno != errno.ENOSPC:
                    raise
                break
    return filler


# ---------------------------------------------------------------------- the clients


class Client:
    """One browser context (a person's browser) with one tab on the server."""

    def __init__(self, browser, number: int, tasks: list[Task], ledger: Ledger,
                 viewport: dict):
        self.context = browser.new_context(viewport=viewport)
        self.number, self.tasks, self.ledger = number, tasks, ledger
        self.driver = None
        self.map: tuple[float, float, float, float] | None = None
        self.task_index, self.round = 0, 0
        self.done_this_round: set[tuple] = set()

    def open(self, url: str) -> None:
        """(Re)opens the tab on the server at ``url`` and calibrates its clicks."""
        from cadon_viz.testing import LabelDriver, hide_notifications

        if self.driver is not None:  # the same address: a reload, from the browser's cache
            try:
                self.driver.page.reload(timeout=180_000)
                self.driver.page.wait_for_selector("canvas", timeout=180_000)
                hide_notifications(self.driver.page)
                self.driver.wait_text("Click mode", 180)
                return
            except Exception:  # noqa: BLE001 - a new tab then
                pass
        self.close_page()
        self.driver = LabelDriver(_Tabs(self.context), url, timeout=180)
        if self.map is None:  # the same layout after each restart: measure it once
            self.map = self.driver.calibrate()
        self.driver.map = self.map

    def close_page(self) -> None:
        if self.driver is not None:
            try:
                self.driver.close()
            except Exception:  # noqa: BLE001 - a page of a killed server may be gone
                pass
            self.driver = None

    # ------------------------------------------------------------------ one step

    def current(self) -> tuple[Task, str] | None:
        """The task and keypoint name to do next (the next round after the last task)."""
        for _ in range(2 * len(self.tasks) + 2):
            task = self.tasks[self.task_index]
            for name in task.names:
                if (task.scene, task.frame, task.object_id, name) not in self.done_this_round:
                    return task, name
            self.task_index += 1
            if self.task_index == len(self.tasks):
                self.task_index, self.round = 0, self.round + 1
                self.done_this_round.clear()
        return None

    def step(self, rng: random.Random, wait: bool = True, timeout: float = 90.0) -> None:
        """Does the next edit: import, accept or place; with ``wait=False`` clicks and
        returns at once (the outcome is then unknown)."""
        found = self.current()
        if found is None:
            return
        task, name = found
        d = self.driver
        key = (task.scene, task.frame, task.object_id, name)
        d.choose("Image", task.image)
        d.choose("Object", task.object)
        frame = (task.scene, task.frame)
        if wait and frame not in self.ledger.imported and task.sims and rng.random() < 0.5:
            self._import(task, timeout)
            return
        d.choose("Keypoint", name)
        accept = (wait and frame in self.ledger.imported and name in task.sims
                  and not self.ledger.attempted(key, "place")
                  and not self.ledger.acknowledged(key) and rng.random() < 0.5)
        if accept:
            before = d.saved_serial()
            d.page.get_by_role("button", name="Accept", exact=True).click()
            outcome, _ = self._outcome(before, timeout)
            self.ledger.add(key, Op("accept", None, outcome))
        else:
            u, v = position(key, self.round)
            before = d.saved_serial()
            d.click_pixel(u, v)
            if not wait:
                self.ledger.add(key, Op("place", (u, v), "unknown"))
                return
            outcome, text = self._outcome(before, timeout)
            value = (u, v)
            if outcome == "saved":
                value = self._placed(text, key) or value
                if value is None:
                    outcome = "unknown"
            self.ledger.add(key, Op("place", value, outcome))
        if self.ledger.ops[key][-1].outcome == "saved":
            self.done_this_round.add(key)

    def _import(self, task: Task, timeout: float) -> None:
        before = self.driver.saved_serial()
        self.driver.button("Import simulation labels")
        outcome, _ = self._outcome(before, timeout)
        self.ledger.count(f"import_{outcome}")
        if outcome == "saved":
            self.ledger.imported[(task.scene, task.frame)] = {
                (task.scene, task.frame, o, n) for o, n in self._sim_keys(task)}

    def _sim_keys(self, task: Task) -> list[tuple[int, str]]:
        """Every (object, name) with a simulation label in this task's frame."""
        return [(t.object_id, n) for tasks in ALL_TASKS for t in tasks
                if (t.scene, t.frame) == (task.scene, task.frame) for n in t.sims]

    def _outcome(self, before: int, timeout: float) -> tuple[str, str]:
        """saved (with the status text), refused, or unknown (no answer, or a repeated
        "NOT saved" that cannot be told from the one before)."""
        d = self.driver
        was_refused = NOT_SAVED in d.text()
        deadline = time.monotonic() + (min(timeout, 8.0) if was_refused else timeout)
        while time.monotonic() < deadline:
            text = d.text()
            if d.saved_serial() > before:
                return "saved", text
            if NOT_SAVED in text and not was_refused:
                return "refused", text
            time.sleep(0.05)
        return "unknown", ""

    @staticmethod
    def _placed(text: str, key: tuple) -> tuple[float, float] | None:
        """The position the page reports for the last "Saved" of ``key``."""
        import re

        found = re.findall(SAVED_PLACE, text)
        if not found:
            return None
        _, name, oid, u, v = found[-1]
        if name != key[3] or int(oid) != key[2]:
            return None
        return float(u), float(v)


ALL_TASKS: list[list[Task]] = []


# ---------------------------------------------------------------------- the run


def export(out: Path) -> tuple[int, dict[tuple, tuple[float, float]], str]:
    """Runs `cadon-label export`; returns its status, the exported keypoints and output."""
    from cadon_viz.data.keypoints import load_keypoints
    from cadon_viz.testing import cadon_label

    target = out / "keypoints.json"
    done = subprocess.run([*cadon_label(), "export", str(target)], capture_output=True,
                          text=True, timeout=600)
    got: dict[tuple, tuple[float, float]] = {}
    if done.returncode == 0:
        content = load_keypoints(target)
        for k in content.keypoints:
            inst = content.instance(k.instance)
            image = content.image(inst.image)
            got[(image.scene, image.frame, inst.object_id, k.name)] = (k.u, k.v)
    return done.returncode, got, (done.stdout + done.stderr).strip()


def sim_positions(dataset: Path) -> dict[tuple, tuple[float, float]]:
    from cadon_viz.data import Dataset
    from cadon_viz.label.schema import load_schema
    from cadon_viz.label.simulation import sim_labels

    ds, schema = Dataset.open(dataset), load_schema(SCHEMA)
    out = {}
    for scene in ds.scenes:
        for index in scene.indices:
            for k, v in sim_labels(scene, index, schema).items():
                out[(k.scene, k.frame, k.object_id, k.name)] = (v.u, v.v)
    return out


class _Tabs:
    """A browser context that opens tabs the way :class:`LabelDriver` asks a browser to."""

    def __init__(self, context):
        self.context = context

    def new_page(self, viewport: dict):
        page = self.context.new_page()
        page.set_viewport_size(viewport)
        return page


def start_server(dataset: Path, out: Path, ledger: Ledger, port: int):
    """``cadon-label serve`` on ``port`` (it binds with SO_REUSEADDR, as after a kill)."""
    from cadon_viz.testing import Server

    Path(tempfile.gettempdir(), f"cadon_label_serve_{port}.log").unlink(missing_ok=True)
    server = Server(dataset, SCHEMA, out, port=port, annotator=ANNOTATOR)
    ledger.count("server_starts")
    return server


def pad_journal(out: Path, most: int = 120) -> None:
    """Appends no-op lines (deleting a key no one labels) until the journal's last page
    has at most ``most`` bytes free, so that once the disk is full the next save is cut
    short by the kernel (the case that used to be acknowledged though torn)."""
    from cadon_viz.label.store import Edit, LabelKey, LabelStore

    store = LabelStore(out)
    nothing = Edit(LabelKey("soak_pad", 0, 0, "none"), None, "soak")
    for _ in range(200):
        free = -store.path.stat().st_size % 4096 if store.path.exists() else 0
        if 0 < free <= most:
            return
        store.apply_many([nothing])


def read_log(server, ledger: Ledger) -> None:
    """Counts what a finished server said about torn lines and refused saves."""
    text = server.log.read_text(errors="replace")
    ledger.count("set_aside_messages", text.count("set aside"))
    server.log.unlink(missing_ok=True)


def soak(args: argparse.Namespace, dataset: Path, disk: Path, full_disk: bool,
         ledger: Ledger, summary: dict) -> None:
    """The clicking, killing and filling; fills ``summary`` and ``ledger``."""
    from playwright.sync_api import sync_playwright

    from cadon_viz.testing import CHROMIUM, CHROMIUM_ARGS, VIEWPORT, free_port

    out = disk / "labels"
    rng = random.Random(args.seed)
    start = time.monotonic()
    deadline = start + args.minutes * 60
    full_from = start + args.full_after * args.minutes * 60
    errors: list[str] = []
    server = filler = None
    port = free_port()
    with sync_playwright() as p:
        # every host but 127.0.0.1 goes to a dead proxy on 127.0.0.1 (loopback bypasses it)
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=[
            *CHROMIUM_ARGS, "--proxy-server=http://127.0.0.1:9"])
        clients = [Client(browser, i, ALL_TASKS[i], ledger, VIEWPORT) for i in range(2)]
        try:
            for _ in range(10_000):  # server lives, bounded
                if time.monotonic() >= deadline:
                    break
                born = time.monotonic()
                server = start_server(dataset, out, ledger, port)
                for c in clients:
                    _guard(errors, ledger, c.open, server.url)
                if full_disk and "disk_full_from_s" not in summary \
                        and time.monotonic() >= full_from:
                    pad_journal(out)
                    filler = fill(disk)
                    summary["disk_full_from_s"] = round(time.monotonic() - start)
                # killed a minute after its start, after a little work on a slow machine
                life_end = min(max(born + args.restart_every, time.monotonic() + args.least),
                               deadline)
                steps = full_steps = 0
                for _ in range(100_000):  # steps of this life, bounded
                    now = time.monotonic()
                    if filler is not None:
                        full = now - start - summary["disk_full_from_s"]
                        if (full >= args.full_for and full_steps >= 3) or full >= 5 * args.full_for:
                            filler = _free(filler, summary, start)
                        full_steps += 1
                    if (now >= life_end and steps >= 2 and filler is None) \
                            or server.proc.poll() is not None or now >= deadline + 300:
                        break
                    steps += 1
                    client = clients[rng.randrange(2)]
                    if not _guard(errors, ledger, client.step, rng):
                        _guard(errors, ledger, client.open, server.url)
                if filler is not None:  # never restart on a full disk: free it first
                    filler = _free(filler, summary, start)
                _guard(errors, ledger, clients[rng.randrange(2)].step, rng, False)
                time.sleep(rng.uniform(0.0, 0.3))  # the save in flight may be cut anywhere
                if server.proc.poll() is None:
                    server.kill()
                    ledger.count("sigkills")
                else:
                    ledger.count("server_died")
                    server.stop()
                read_log(server, ledger)
                server = None
                print(f"soak {round((time.monotonic() - start) / 60, 1)} min: "
                      f"{json.dumps(ledger.counts, sort_keys=True)}", file=sys.stderr, flush=True)
        finally:
            if server is not None:
                server.stop()
                read_log(server, ledger)
            if filler is not None:
                _free(filler, summary, start)
            summary["network"] = "127.0.0.1 only (other hosts go to a dead local proxy)"
            for c in clients:
                c.close_page()
            browser.close()
    summary["page_errors"] = errors[:5]
    summary["soak_min"] = round((time.monotonic() - start) / 60, 1)


def _guard(errors: list[str], ledger: Ledger, action, *args) -> bool:
    """Runs ``action(*args)``; a page that timed out or went away is noted, not fatal."""
    try:
        action(*args)
    except Exception as e:  # noqa: BLE001 - a stuck page is reopened by the caller
        errors.append(f"{type(e).__name__}: {str(e)[:160]}")
        ledger.count("page_errors")
        return False
    return True


def _free(filler: Path, summary: dict, start: float) -> None:
    """Deletes the filler (the disk has room again); returns None for the caller's handle."""
    filler.unlink(missing_ok=True)
    summary["disk_freed_at_s"] = round(time.monotonic() - start)
    return None


def run(args: argparse.Namespace) -> dict:
    """The whole soak: dataset, disk, clients, then the export check."""
    from cadon_viz.sim.presets import generate_dataset

    work = Path(args.work or tempfile.mkdtemp(prefix="soak_labelling_"))
    work.mkdir(parents=True, exist_ok=True)
    dataset = work / "tiny"
    if not dataset.exists():
        generate_dataset(dataset, preset="tiny", seed=0, progress=False)
    ALL_TASKS[:] = plan(dataset)
    disk = work / "disk"
    why_not = mount_tmpfs(disk, args.disk_size)
    ledger = Ledger()
    summary: dict = {"minutes": args.minutes, "restart_every_s": args.restart_every,
                     "disk": f"tmpfs {args.disk_size}" if why_not is None else
                     f"no tmpfs ({why_not}): full-disk phase skipped"}
    try:
        soak(args, dataset, disk, why_not is None, ledger, summary)
        out = disk / "labels"
        rc, exported, said = export(out)
        summary.update(export_rc=rc, exported_keypoints=len(exported))
        if rc:
            summary["export_output"] = said[-400:]
        summary.update(check(ledger, exported, sim_positions(dataset)))
        summary["torn_side_files"] = len(list(out.glob("journal.torn-*")))
    finally:
        if why_not is None:
            unmount(disk)
    summary["counts"] = dict(sorted(ledger.counts.items()))
    refusals = sum(v for k, v in ledger.counts.items() if k.endswith("_refused"))
    summary["full_disk_refusals_seen"] = refusals
    summary["ok"] = bool(summary["export_rc"] == 0 and summary["n_missing"] == 0
                         and summary["n_wrong_position"] == 0
                         and summary["refused_but_saved"] == 0
                         and summary["imported_missing"] == 0
                         and (refusals > 0 or why_not is not None)
                         and summary["keys_checked"] > 0)
    if not args.keep and args.work is None:
        shutil.rmtree(work, ignore_errors=True)
    return summary


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--minutes", type=float, default=20.0, help="how long to run")
    parser.add_argument("--restart-every", type=float, default=60.0,
                        help="seconds between SIGKILLs of the server")
    parser.add_argument("--disk-size", default="1m", help="size of the labelling tmpfs")
    parser.add_argument("--least", type=float, default=30.0,
                        help="seconds of clicking each server life gets at least")
    parser.add_argument("--full-after", type=float, default=0.3,
                        help="fill the disk at the first restart after this part of the run")
    parser.add_argument("--full-for", type=float, default=40.0,
                        help="seconds the disk stays full")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--work", help="work folder (default: a new temporary one)")
    parser.add_argument("--keep", action="store_true", help="keep the temporary work folder")
    summary = run(parser.parse_args(argv))
    print(json.dumps(summary, sort_keys=True))
    return 0 if summary["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
