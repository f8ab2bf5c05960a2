# SPDX-License-Identifier: LGPL-2.1-or-later
"""What the task panels have in common, written once.

``TransactionPanel``: the panel holds one transaction of its document ``self.doc`` (opened
by the panel when it starts).  OK commits it and Cancel aborts it, so everything done in the
panel is one undo step.  A panel defines ``_close()`` (release what it holds and close the
dialog) and may define ``before_commit()``.
"""
from PySide import QtGui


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
