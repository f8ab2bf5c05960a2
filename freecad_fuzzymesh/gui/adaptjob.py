# SPDX-License-Identifier: LGPL-2.1-or-later
"""The adaptive loop driven from the GUI thread, without blocking it.

``fem.adapt.AdaptiveLoop.tasks()`` does the document work itself and hands out two kinds
of task: a computation (meshing, the estimate, the result pattern's field), run here in a
worker thread, and a CalculiX process, started here and polled.  ``poll()`` is called by
the panel's QTimer: it resumes the loop when the task has ended, so every document change
happens in the GUI thread.  ``cancel()`` stops the meshing at its next stage or kills
CalculiX; the loop then restores the last solved step.
"""
import threading
import time

from ..errors import CancelledError
from ..fem.adapt import Compute, Solve


class AdaptRun:
    """One run of an AdaptiveLoop; ``done``, ``error``, ``loop.history``."""

    def __init__(self, loop):
        self.loop = loop
        self.gen = loop.tasks()
        self.task = None
        self.thread = None
        self.outcome = None
        self.cancel_requested = False
        self.done = False
        self.error = None
        self.inner = ""
        self.t0 = time.perf_counter()
        # the GUI thread's longest share of the run (seconds, the stage it ended): the
        # document's updates, FreeCAD's CalculiX writer and result import
        self.longest_resume = (0.0, "")

    # ---- the worker's progress: False once Cancel was pressed
    def _progress(self, fraction, text):
        self.inner = text
        return not self.cancel_requested

    def start(self):
        self._resume(None)
        return self

    def cancel(self):
        self.cancel_requested = True

    def _resume(self, value, exc=None):
        t, stage = time.perf_counter(), self.loop.stage
        try:
            self._advance(value, exc)
        finally:
            self.longest_resume = max(self.longest_resume,
                                      (time.perf_counter() - t, stage))

    def _advance(self, value, exc):
        try:
            task = self.gen.throw(exc) if exc is not None else self.gen.send(value)
        except StopIteration:
            self._finish()
            return
        except CancelledError:
            self._finish(cancelled=True)
            return
        except Exception as e:          # a FuzzyMesh error or a bug: shown by the panel
            self.error = e
            self._finish()
            return
        self.task = task
        if isinstance(task, Compute):
            self.outcome = None
            self.thread = threading.Thread(target=self._work, args=(task,), daemon=True,
                                           name="FuzzyMesh adapt")
            self.thread.start()
        else:
            try:
                task.job.start()
            except Exception as e:
                self._resume(None, e)

    def _work(self, task):
        try:
            self.outcome = ("ok", task.fn(self._progress))
        except BaseException as e:         # handed to the loop in the GUI thread
            self.outcome = ("error", e)

    def _finish(self, cancelled=False):
        self.done = True
        self.task = None
        if cancelled:
            h = self.loop.history
            h.cancelled = True
            h.reason = ("cancelled during %s; the last solved mesh and result are kept"
                        % self.loop.stage)

    def poll(self):
        """Resume the loop when its task has ended (call from the GUI thread)."""
        if self.done or self.task is None:
            return
        task = self.task
        if isinstance(task, Compute):
            if self.thread.is_alive():
                return
            how, value = self.outcome
            if how == "ok" and self.cancel_requested:
                self._resume(None, CancelledError("adaptive loop cancelled"))
            elif how == "ok":
                self._resume(value)
            else:
                self._resume(None, value)
            return
        if self.cancel_requested:
            task.job.kill()
            self._resume(None, CancelledError("adaptive loop cancelled during the solve"))
        elif task.job.poll():
            self._resume(None)

    def wait(self, timeout=600.0, process_events=None):
        """Poll until the run has ended (for scripts and tests)."""
        t = time.perf_counter()
        while not self.done and time.perf_counter() - t < timeout:
            if process_events is not None:
                process_events()
            time.sleep(0.02)
            self.poll()
        return self.done
