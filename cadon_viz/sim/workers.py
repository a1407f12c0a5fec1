"""Worker processes beside the render loop: one computes ground truth and writes the
frame files while the next frame renders; one runs the viewpoints' inverse kinematics
ahead of it (its own copy of the rig gives the same poses).

Why processes, and why this hand-over:

- pybullet keeps the GIL while it renders, so a thread would only run between frames.
- A ``ProcessPoolExecutor`` hands work over in a feeder thread, which also needs the
  GIL: frame i reached its worker only after frame i + 1 had rendered.
- So the render loop copies each frame's arrays into a shared-memory slot (Linux
  ``memfd``, sent once to the worker as a file descriptor) and sends only a small
  message. Piping the 3 MB frame instead cost about 5 ms a frame of waiting for the
  worker to read it.
- Workers run at idle priority (``SCHED_IDLE``): they use the cores the renderer leaves
  free and do not slow the render itself.
"""

from __future__ import annotations

import mmap
import multiprocessing
import os
from collections import deque
from collections.abc import Iterator
from concurrent.futures import Future
from dataclasses import replace
from multiprocessing import reduction
from typing import TYPE_CHECKING, Any

import numpy as np

from cadon_viz.sim.truth import FrameTruth, RenderedFrame, truth_and_files
from cadon_viz.sim.worker_side import idle_priority, messages, portable, quiet_end

if TYPE_CHECKING:
    from cadon_viz.sim.world import World, WorldConfig

SLOTS = 3  # frames a worker can hold at once (the render loop keeps 2 in flight)
_ARRAYS = ("rgb", "depth", "seg")
_SHARED = hasattr(os, "memfd_create") and hasattr(reduction, "send_handle")


class FrameWorkers:
    """Worker processes for :func:`truth_and_files`, started once per generate run.

    Args:
        processes: Worker processes; 0 computes in the calling thread (tests, debugging).
        world_config: The rig of the rendering world. Given (and ``processes`` > 0), one
            more idle-priority process runs the inverse kinematics of each scene's
            viewpoints ahead of the render loop (:meth:`views`).
    """

    def __init__(self, processes: int = 1, world_config: WorldConfig | None = None):
        self.processes = int(processes)
        self._workers: list[_Worker] = []
        self._views: _ViewFinder | None = None
        self._next = 0
        if self.processes > 0:
            # spawn: forking a process that holds an EGL context and LLVM threads is unsafe
            context = multiprocessing.get_context("spawn")
            try:
                if world_config is not None:
                    self._views = _ViewFinder(context, world_config)
                # Without memfd a frame would go through the pipe, and the render loop and
                # the worker could each block sending to the other: compute it here instead.
                for _ in range(self.processes if _SHARED else 0):
                    self._workers.append(_Worker(context))
            except BaseException:
                self.close()
                raise

    def views(self, world: World, candidates, frames: int) -> Iterator[tuple[np.ndarray,
                                                                            np.ndarray]]:
        """The first ``frames`` reachable candidate camera poses, as ``(T_world_camera,
        joint angles)`` from :meth:`World.reach`: from the IK process where it runs for
        this world's rig (the same results), else computed here one by one."""
        if self._views is not None and self._views.config == world.config:
            return self._views.views(candidates, frames)
        return _reach_inline(world, candidates, frames)

    def submit(self, frame: RenderedFrame, truth: FrameTruth) -> Future:
        """Starts one frame's ground truth and files; the future gives its keypoints."""
        if not self._workers:
            future: Future = Future()
            try:
                future.set_result(truth_and_files(frame, truth))
            except Exception as exc:  # noqa: BLE001 - handed to the caller via the future
                future.set_exception(exc)
            return future
        worker = self._workers[self._next % len(self._workers)]
        self._next += 1
        return worker.submit(frame, truth)

    def close(self) -> None:
        for worker in self._workers:
            worker.close()
        self._workers = []
        if self._views is not None:
            self._views.close()
            self._views = None

    def __enter__(self) -> FrameWorkers:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


class _PipeFuture(Future):
    """A future whose result is read from its worker's pipe when it is asked for."""

    def __init__(self, worker: _Worker, slot: int) -> None:
        super().__init__()
        self.worker, self.slot = worker, slot

    def result(self, timeout: float | None = None) -> Any:
        if not self.done():
            self.worker.receive_until(self)
        return super().result(timeout)

    def exception(self, timeout: float | None = None) -> BaseException | None:
        if not self.done():
            self.worker.receive_until(self)
        return super().exception(timeout)


class _Worker:
    """One worker process, its pipe and its shared-memory slots.

    Results come back in the order frames were sent; a slot is reused only once the
    reply for the frame in it has been read. Once the pipe fails, every waiting future
    fails with the same error and the worker takes no more frames.
    """

    def __init__(self, context) -> None:
        self._waiting: deque[_PipeFuture] = deque()
        self._slots: list[mmap.mmap | None] = [None] * SLOTS
        self._free = deque(range(SLOTS))
        self._broken: BaseException | None = None
        self._link = _Link(context, _serve, (), "cadon-viz-truth")

    def submit(self, frame: RenderedFrame, truth: FrameTruth) -> Future:
        self._check()
        while not self._free:
            self._receive_oldest()
        arrays = [np.ascontiguousarray(getattr(frame, name)) for name in _ARRAYS]
        small = replace(frame, **{name: None for name in _ARRAYS})
        slot = self._free.popleft()
        try:
            self._ensure(slot, sum(a.nbytes for a in arrays))
            specs, offset = [], 0
            for a in arrays:
                np.frombuffer(self._slots[slot], np.uint8, a.nbytes, offset)[:] = \
                    a.reshape(-1).view(np.uint8)
                specs.append((offset, a.shape, a.dtype.str))
                offset += a.nbytes
            self._link.send(("frame", small, truth, slot, specs))
        except WorkerStopped as exc:
            self._free.appendleft(slot)
            self._fail_all(exc)
            raise
        except BaseException:
            self._free.appendleft(slot)
            raise
        future = _PipeFuture(self, slot)
        self._waiting.append(future)
        return future

    def _check(self) -> None:
        if self._broken is not None:
            raise RuntimeError(str(self._broken)) from self._broken

    def _ensure(self, slot: int, nbytes: int) -> None:
        """Gives ``slot`` at least ``nbytes`` of shared memory, shared with the worker."""
        current = self._slots[slot]
        if current is not None and len(current) >= nbytes:
            return
        fd = os.memfd_create(f"cadon-viz-frame-{slot}")
        try:
            os.ftruncate(fd, nbytes)
            buffer = mmap.mmap(fd, nbytes)
            self._link.send(("slot", slot, nbytes))
            try:
                reduction.send_handle(self._link.conn, fd, self._link.process.pid)
            except OSError as exc:
                raise self._link.stopped() from exc
        finally:
            os.close(fd)
        if current is not None:
            current.close()
        self._slots[slot] = buffer

    def receive_until(self, future: _PipeFuture) -> None:
        while not future.done():
            self._check()
            self._receive_oldest()

    def _receive_oldest(self) -> None:
        """Reads the reply for the oldest frame sent (a cancelled frame's is dropped)."""
        oldest = self._waiting.popleft()
        try:
            ok, value = self._link.receive()
        except BaseException as exc:
            self._waiting.appendleft(oldest)
            self._fail_all(exc)
            raise
        self._free.append(oldest.slot)
        if oldest.cancelled():
            return
        if ok:
            oldest.set_result(value)
        else:
            oldest.set_exception(value)

    def _fail_all(self, exc: BaseException) -> None:
        self._broken = exc
        for future in self._waiting:
            if not future.done():
                future.set_exception(exc)
        self._waiting.clear()

    def close(self) -> None:
        self._link.close()
        for buffer in self._slots:
            if buffer is not None:
                buffer.close()
        self._slots = [None] * SLOTS


class WorkerStopped(RuntimeError):
    """A worker process died or could not start (the message names it)."""


class _Link:
    """The render loop's end of a pipe to a spawned worker process; errors name it.

    Args:
        context: A ``spawn`` multiprocessing context.
        target: The worker's loop, called as ``target(conn, *args)``; it sends one
            message when it is ready, which the constructor waits for.
        args: More arguments for ``target``.
        name: Process name (shown in errors).
    """

    def __init__(self, context, target, args: tuple, name: str) -> None:
        self.conn, child = context.Pipe(duplex=True)
        self.process = context.Process(target=target, args=(child, *args), daemon=True,
                                       name=name)
        self.process.start()
        child.close()
        try:
            self.receive(starting=True)
        except BaseException:
            self.close()
            raise

    def send(self, message: Any) -> None:
        try:
            self.conn.send(message)
        except OSError as exc:
            raise self.stopped() from exc

    def receive(self, starting: bool = False) -> Any:
        try:
            return self.conn.recv()
        except (EOFError, OSError) as exc:
            raise self.stopped(starting) from exc

    def stopped(self, starting: bool = False) -> WorkerStopped:
        self.process.join(timeout=1)
        code = self.process.exitcode
        if starting:
            return WorkerStopped(
                f"the {self.process.name} worker process did not start (exit code {code})")
        return WorkerStopped(f"the {self.process.name} worker process stopped (exit code "
                             f"{code}); frames not yet committed are redone on resume")

    def close(self) -> None:
        try:
            self.conn.send(None)
        except (OSError, ValueError):
            pass
        self.process.join(timeout=10)
        if self.process.is_alive():
            self.process.kill()
            self.process.join()
        self.conn.close()


def _serve(conn) -> None:
    """A worker's loop: frames in, ``(ok, keypoints or exception)`` out; None stops it."""
    with quiet_end():
        _serve_frames(conn)


def _serve_frames(conn) -> None:
    import cadon_viz.data.writer  # noqa: F401 - imported before the first frame

    idle_priority()
    slots: dict[int, mmap.mmap] = {}
    conn.send((True, None))  # ready: imports done
    for message in messages(conn):
        if message[0] == "slot":
            _, slot, nbytes = message
            fd = reduction.recv_handle(conn)
            try:
                slots[slot] = mmap.mmap(fd, nbytes)
            finally:
                os.close(fd)
            continue
        _, frame, truth, slot, specs = message
        try:
            arrays = {name: np.frombuffer(slots[slot], np.dtype(dtype), int(np.prod(shape)),
                                          offset).reshape(shape)
                      for name, (offset, shape, dtype) in zip(_ARRAYS, specs, strict=True)}
            conn.send((True, truth_and_files(replace(frame, **arrays), truth)))
        except Exception as exc:  # noqa: BLE001 - sent back to the render loop
            conn.send((False, portable(exc)))


def _reach_inline(world: World, candidates, frames: int):
    found = 0
    for T in candidates:
        if found == frames:
            return
        reached = world.reach(T)
        if reached is not None:
            found += 1
            yield reached


class _ViewFinder:
    """A process with its own copy of the rig that runs :meth:`World.reach` over a
    scene's candidates and streams the reachable poses back as it finds them."""

    def __init__(self, context, config: WorldConfig) -> None:
        self.config = config
        self._request = 0
        self._link = _Link(context, _serve_views, (config,), "cadon-viz-ik")

    def views(self, candidates, frames: int):
        self._request += 1
        request = self._request
        self._link.send((request, [np.asarray(T) for T in candidates], int(frames)))
        while True:
            tag, *value = self._link.receive()
            if tag != request:
                continue  # left over from a scene that stopped early
            if not value:
                return
            yield value[0], value[1]

    def close(self) -> None:
        self._link.close()


def _serve_views(conn, config: WorldConfig) -> None:
    from cadon_viz.sim.world import World

    idle_priority()
    with quiet_end(), World(config, renderer="none") as world:
        conn.send(("ready",))  # the robot is loaded
        for request, candidates, frames in messages(conn):
            for T, q in _reach_inline(world, candidates, frames):
                conn.send((request, T, q))
            conn.send((request,))
