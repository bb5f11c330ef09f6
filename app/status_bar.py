"""The window's status bar: a message cut to fit with "…", its whole text in a tooltip.

Qt's ``QStatusBar`` clips a message that is wider than the room the
permanent labels leave it: the start hint read "...(M: sculpt mod" at the
window's default size.  :class:`ElidingStatusBar` draws it elided instead
(``QFontMetrics.elidedText``, the end replaced by "…") and shows the whole
message as a tooltip over it.  ``currentMessage()`` is always the whole
text.
"""
from __future__ import annotations

from PySide6 import QtCore, QtGui, QtWidgets
from PySide6.QtCore import Qt

#: The message's left margin and the gap before the first permanent widget
#: (pixels, as ``QStatusBar`` lays its message out).
MESSAGE_LEFT = 6
MESSAGE_GAP = 2


class ElidingStatusBar(QtWidgets.QStatusBar):
    """A status bar whose message is elided to its room, the whole text in a tooltip."""

    def __init__(self, parent=None):
        super().__init__(parent)
        self._permanent: list[QtWidgets.QWidget] = []
        self.messageChanged.connect(lambda _text: self.update())

    def addPermanentWidget(self, widget, stretch: int = 0) -> None:  # noqa: N802 - Qt API
        self._permanent.append(widget)
        super().addPermanentWidget(widget, stretch)

    def removeWidget(self, widget) -> None:  # noqa: N802 - Qt API
        if widget in self._permanent:
            self._permanent.remove(widget)
        super().removeWidget(widget)

    def message_rect(self) -> QtCore.QRect:
        """The room of the message: from the left margin to the first permanent widget shown."""
        right = self.width() - 12
        shown = [w.x() for w in self._permanent if w.isVisible()]
        if shown:
            right = min(right, min(shown) - MESSAGE_GAP)
        return QtCore.QRect(MESSAGE_LEFT, 0, max(0, right - MESSAGE_LEFT), self.height())

    def message_fits(self) -> bool:
        """Whether the message shown now (if any) fits its room whole."""
        text = self.currentMessage()
        return not text or self.fontMetrics().horizontalAdvance(text) <= self.message_rect().width()

    def shown_message(self) -> str:
        """The message as drawn: the whole text, or its start and "…"."""
        return self.fontMetrics().elidedText(self.currentMessage(), Qt.ElideRight, self.message_rect().width())

    def paintEvent(self, event):  # noqa: N802 - Qt API
        if not self.currentMessage():
            super().paintEvent(event)
            return
        # As QStatusBar::paintEvent, with the message elided.
        painter = QtGui.QPainter(self)
        style = self.style()
        opt = QtWidgets.QStyleOption()
        opt.initFrom(self)
        style.drawPrimitive(QtWidgets.QStyle.PE_PanelStatusBar, opt, painter, self)
        for widget in self._permanent:
            if widget.isVisible():
                item = QtWidgets.QStyleOption()
                item.rect = widget.geometry().adjusted(-2, -1, 2, 1)
                item.palette = self.palette()
                item.state = QtWidgets.QStyle.State_None
                style.drawPrimitive(QtWidgets.QStyle.PE_FrameStatusBarItem, item, painter, widget)
        painter.setPen(self.palette().windowText().color())
        painter.drawText(self.message_rect(), Qt.AlignLeading | Qt.AlignVCenter | Qt.TextSingleLine,
                         self.shown_message())
        painter.end()

    def event(self, event):
        if event.type() == QtCore.QEvent.ToolTip:
            if self.currentMessage() and self.message_rect().contains(event.pos()):
                if self.message_fits():
                    QtWidgets.QToolTip.hideText()
                else:
                    QtWidgets.QToolTip.showText(event.globalPos(), self.currentMessage(), self)
                return True
        return super().event(event)
