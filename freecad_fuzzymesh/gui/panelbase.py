# SPDX-License-Identifier: LGPL-2.1-or-later
"""What the task panels have in common, written once.

``TransactionPanel``: the panel holds one transaction of its document ``self.doc`` (opened
by the panel when it starts).  OK commits it and Cancel aborts it, so everything done in the
panel is one undo step.  A panel defines ``_close()`` (release what it holds and close the
dialog) and may define ``before_commit()``.

``BackgroundRunPanel``: the panel runs one job at a time away from the GUI thread, with the
progress bar ``pr_progress``, the stage label ``l_stage`` and the button ``pb_cancel`` of its
form.  A run is an object with ``start()`` (returning itself), ``cancel()``,
``cancel_requested``, ``done`` and ``t0`` (``meshjob.MeshRun``, ``adaptjob.AdaptRun``); a
QTimer in the GUI thread polls it every 100 ms.  A panel calls ``init_run()`` once its form
is loaded, starts a run with ``start_run(make_run, text)`` and defines what differs:

  ``show_progress(run)``  each tick while the run is on (``show_stage`` helps)
  ``show_outcome(run)``   once, when the run has ended (``self.run`` is None by then)
  ``update_widgets()``    enable the form for ``self.running``
"""
import time

from PySide import QtCore, QtGui

import FreeCAD

from ..errors import FuzzyMeshError

translate = FreeCAD.Qt.translate


def error_html(text):
    """A message for a label, in red."""
    return '<span style="color:#b00">%s</span>' % text


class TransactionPanel:
    """OK and Cancel of a task panel that holds one transaction of ``self.doc``."""

    def getStandardButtons(self):
        return int(QtGui.QDialogButtonBox.Ok | QtGui.QDialogButtonBox.Cancel)

    def before_commit(self):
        """What OK does before the panel closes and the transaction is committed."""

    def accept(self):
        self.before_commit()
        self._close()
        self.doc.commitTransaction()
        return True

    def reject(self):
        self._close()
        self.doc.abortTransaction()
        return True


class BackgroundRunPanel:
    """Start, Cancel, progress and the polling timer of a task panel that runs a job in the
    background; ``self.run`` is the run going on, or None."""

    wait_timeout = 120.0        # seconds ``wait()`` waits at the most

    def init_run(self):
        self.run = None
        self.form.pb_cancel.clicked.connect(self.cancel)
        self.timer = QtCore.QTimer()
        self.timer.setInterval(100)
        self.timer.timeout.connect(self.poll)

    def show_error(self, text):
        self.form.l_stage.setText(error_html(text))

    def show_stage(self, fraction, text, t0):
        """The progress bar at *fraction* and, unless *text* is None, *text* and the seconds
        since *t0* in the stage label."""
        self.form.pr_progress.setValue(int(round(100 * fraction)))
        if text is not None:
            self.form.l_stage.setText("%s (%.1f s)" % (text, time.perf_counter() - t0))

    def start_run(self, make_run, text):
        """Start the run ``make_run()`` returns, showing *text*; False, with the reason in the
        stage label, when it raises a FuzzyMeshError, or when a run is on already."""
        if self.run is not None:
            return False
        try:
            run = make_run()
        except FuzzyMeshError as exc:
            self.show_error(exc)
            return False
        self.run = run.start()
        self.form.pr_progress.setValue(0)
        self.form.l_stage.setText(text)
        self.update_widgets()
        self.timer.start()
        return True

    def cancel(self):
        if self.run is not None:
            self.run.cancel()
            self.form.l_stage.setText(translate("FuzzyMesh", "cancelling..."))

    @property
    def running(self):
        return self.run is not None

    def poll(self):
        run = self.run
        if run is None:
            self.timer.stop()
            return
        self.show_progress(run)
        if not run.done:
            return
        self.timer.stop()
        self.run = None
        self.show_outcome(run)
        self.update_widgets()

    def wait(self, timeout=None):
        """Process events until the run has ended (for scripts and tests)."""
        timeout = self.wait_timeout if timeout is None else timeout
        t = time.perf_counter()
        while self.run is not None and time.perf_counter() - t < timeout:
            QtGui.QApplication.processEvents()
            time.sleep(0.02)
            self.poll()
        return self.run is None
