# SPDX-License-Identifier: LGPL-2.1-or-later
"""Meshing a mesh object away from the GUI thread, for commands outside the task panel.

A worker thread (``MeshRun``, the task panel's too) computes; a QTimer in the GUI thread
polls it and drives a progress dialog whose Cancel stops the run at its next stage.  The
dialog is application-modal, so FreeCAD keeps drawing and answering while the part meshes
but no other command changes the document meanwhile; the transaction the caller opened is
committed when the run ends, so the command stays one undo step.  A finished run is written
to the object in the GUI thread; a cancelled or failed one leaves the last good mesh (none,
for a new object) and says why in ``Status``, as the task panel does.
"""
import threading
import time

from PySide import QtCore, QtGui

import FreeCAD
import FreeCADGui

from ..app import meshobject as mo
from ..errors import CancelledError, FuzzyMeshError

translate = FreeCAD.Qt.translate


class MeshRun:
    """One meshing run in a worker thread; poll ``done``, read ``mesh`` or ``error``."""

    def __init__(self, job):
        self.job = job
        self.fraction = 0.0
        self.text = translate("FuzzyMesh", "starting")
        self.cancel_requested = False
        self.mesh = None
        self.quality = None
        self.error = None
        self.t0 = time.perf_counter()
        self.seconds = 0.0
        self.thread = threading.Thread(target=self._work, name="FuzzyMesh run", daemon=True)

    def start(self):
        self.thread.start()
        return self

    def progress(self, fraction, text):
        self.fraction = float(fraction)
        self.text = text
        return not self.cancel_requested

    def cancel(self):
        self.cancel_requested = True

    @property
    def done(self):
        return not self.thread.is_alive()

    def wait(self, timeout=None):
        self.thread.join(timeout)

    def _work(self):
        try:
            mesh = mo.run_prepared(self.job, self.progress)
            if self.cancel_requested:
                raise CancelledError("meshing cancelled during: %s" % self.text)
            self.quality = mesh.quality()
            self.mesh = mesh
        except FuzzyMeshError as exc:
            self.error = exc
        except Exception as exc:  # an unforeseen bug must reach the panel, not kill the thread
            self.error = exc
        finally:
            self.seconds = time.perf_counter() - self.t0



def apply_run(obj, run):
    """Write the outcome of a finished MeshRun to *obj*: (True, mesh) or (False, reason)."""
    if run.mesh is not None:
        mo.apply_mesh(obj, run.mesh)
        obj.purgeTouched()                  # the stored mesh is up to date with the settings
        for p in getattr(obj, "Group", []) or []:
            p.purgeTouched()
        return True, run.mesh
    exc = run.error
    if isinstance(exc, CancelledError):
        why = translate("FuzzyMesh", "cancelled, last good mesh kept ({})").format(exc)
    else:
        why = translate("FuzzyMesh", "failed, last good mesh kept: {}").format(exc)
        FreeCAD.Console.PrintError("FuzzyMesh %s: %s\n" % (obj.Label, exc))
        show_failure_place(obj, exc)
    obj.Status = why
    obj.purgeTouched()
    return False, why


def show_failure_place(obj, exc):
    """Select the face or edge a MeshingError names, so that the 3-D view shows where."""
    part = getattr(obj, "Shape", None)
    subs = [name % n for name, n in (("Face%d", getattr(exc, "face", None)),
                                     ("Edge%d", getattr(exc, "edge", None))) if n]
    if part is None or not subs:
        return
    FreeCADGui.Selection.clearSelection()
    for sub in subs:
        FreeCADGui.Selection.addSelection(part, sub)


class BackgroundMesh:
    """One run of *obj* with a progress dialog; ``BackgroundMesh.current`` is the running one
    (for macros and tests: ``wait()``, ``cancel()``, ``dialog``)."""

    current = None

    def __init__(self, obj, commit=True, on_done=None):
        self.obj = obj
        self.doc = obj.Document
        self.commit = commit
        self.on_done = on_done
        self.outcome = None
        self.run = None
        self.dialog = None
        self._polling = False
        self.timer = QtCore.QTimer()
        self.timer.setInterval(100)
        self.timer.timeout.connect(self.poll)

    def start(self):
        """Read the job from the document, start the worker and show the dialog."""
        try:
            job = mo.prepare_run(self.obj)
        except FuzzyMeshError as exc:
            self.obj.Status = translate("FuzzyMesh", "failed: {}").format(exc)
            FreeCAD.Console.PrintError("FuzzyMesh %s: %s\n" % (self.obj.Label, exc))
            self.outcome = (False, str(exc))
            self._close()
            return self
        BackgroundMesh.current = self
        self.run = MeshRun(job).start()
        d = QtGui.QProgressDialog(translate("FuzzyMesh", "Meshing {}...").format(self.obj.Label),
                                  translate("FuzzyMesh", "Cancel"), 0, 100,
                                  FreeCADGui.getMainWindow())
        d.setWindowTitle(translate("FuzzyMesh", "FuzzyMesh"))
        d.setWindowModality(QtCore.Qt.ApplicationModal)
        d.setAutoClose(False)
        d.setAutoReset(False)
        d.setMinimumDuration(0)
        d.canceled.connect(self.cancel)
        d.setValue(0)
        d.show()
        self.dialog = d
        self.timer.start()
        return self

    def cancel(self):
        if self.run is not None and not self.run.cancel_requested:
            self.run.cancel()
            if self.dialog is not None:
                self.dialog.setLabelText(translate("FuzzyMesh", "cancelling at the next stage..."))

    @property
    def running(self):
        return self.run is not None and self.outcome is None

    def poll(self):
        # a modal progress dialog's setValue processes events, so the timer can call poll
        # again from inside it: that inner call would finish the run and close the dialog
        # under the outer one, and the outer one would then apply the run a second time
        if self._polling:
            return
        self._polling = True
        try:
            self._poll()
        finally:
            self._polling = False

    def _poll(self):
        run = self.run
        if self.outcome is not None:
            return
        if run is None:
            self.timer.stop()
            return
        if self.dialog is not None and not run.cancel_requested:
            self.dialog.setValue(int(round(100 * run.fraction)))
            self.dialog.setLabelText("%s: %s (%.1f s)" % (self.obj.Label, run.text,
                                                        time.perf_counter() - run.t0))
        if not run.done:
            return
        self.timer.stop()
        self.outcome = apply_run(self.obj, run)
        self._close()

    def _close(self):
        if self.dialog is not None:
            self.dialog.close()
            self.dialog.deleteLater()
            self.dialog = None
        if self.commit:
            self.doc.commitTransaction()
        if BackgroundMesh.current is self:
            BackgroundMesh.current = None
        if self.on_done is not None:
            self.on_done(self)

    def wait(self, timeout=120.0):
        """Process events until the run has ended (for scripts and tests)."""
        t = time.perf_counter()
        while self.outcome is None and time.perf_counter() - t < timeout:
            QtGui.QApplication.processEvents()
            time.sleep(0.02)
            self.poll()
        return self.outcome is not None
