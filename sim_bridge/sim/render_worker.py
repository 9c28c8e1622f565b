"""Renders camera frames on their own thread, from snapshots of the physics state.

Software rendering of a 640x480 frame costs tens of ms, a 1 kHz physics step ~11 us: in the
physics thread the frames would stall the servo loop. The physics thread copies the state
(mj_copyData, a few us) when a frame is due and goes on; this thread renders it and hands the
frame on with the snapshot's own tag (its physics time and stamp). A frame that comes due
while the previous one is still rendering is dropped and counted, as a camera driver drops
frames it cannot deliver.
"""
from __future__ import annotations

import threading
import time
from typing import Any, Callable

import mujoco

from sim_bridge.sim.realsense import CameraConfig, CameraFrame, CameraRig


class RenderWorker:
    """submit(data, tag) -> False when busy (dropped); deliver({camera name: frame}, tag) on
    this thread: every camera of the rig renders each exposure."""

    def __init__(self, model: mujoco.MjModel, configs: dict[str, CameraConfig],
                 deliver: Callable[[dict[str, CameraFrame], Any], None]) -> None:
        self._model = model
        self._configs = dict(configs)
        self._deliver = deliver
        self._snapshot = mujoco.MjData(model)
        self._tag: Any = None
        self._job = threading.Condition()
        self._busy = False
        self._closed = False
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self.rendered = 0
        self.dropped = 0
        self.render_s: list[float] = []
        self._thread = threading.Thread(target=self._run, name="sim-render", daemon=True)
        self._thread.start()
        self._ready.wait()  # the renderer (its GL context) is created on this thread
        if self._error is not None:
            raise self._error

    def submit(self, data: mujoco.MjData, tag: Any) -> bool:
        with self._job:
            if self._busy:
                self.dropped += 1
                return False
            mujoco.mj_copyData(self._snapshot, self._model, data)
            self._tag, self._busy = tag, True
            self._job.notify()
        return True

    def _run(self) -> None:
        try:
            camera = CameraRig(self._model, self._configs)
        except BaseException as error:  # reported by the constructor
            self._error = error
            self._ready.set()
            return
        self._ready.set()
        try:
            while True:
                with self._job:
                    while not self._busy and not self._closed:
                        self._job.wait()
                    if self._closed:
                        return
                start = time.perf_counter()
                frame = camera.render(self._snapshot)
                self.render_s.append(time.perf_counter() - start)
                self.render_s = self.render_s[-1000:]
                self.rendered += 1
                self._deliver(frame, self._tag)
                with self._job:
                    self._busy = False
        finally:
            camera.close()

    def close(self) -> None:
        with self._job:
            self._closed = True
            self._job.notify()
        self._thread.join(timeout=5.0)
