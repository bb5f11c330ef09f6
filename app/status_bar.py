"""The window's status bar: a message wrapped on two lines, cut to fit with "…", its whole text in a tooltip.

Qt's ``QStatusBar`` clips a message that is wider than the room the
permanent labels leave it: the start hint read "...(M: sculpt mod" at the
window's default size.  :class:`ElidingStatusBar` is two lines of text
high; it wraps the message at its words onto them and, if it is longer
still, ends the second line with "…" (``QFontMetrics.elidedText``), and it
shows the whole message as a tooltip over it.  ``currentMessage()`` is
always the whole text.
"""
from __future__ import annotations

from PySide6 import QtCore, QtGui, QtWidgets
from PySide6.QtCore import Qt

#: The message's left margin and the gap before the first permanent widget
#: (pixels, as ``QStatusBar`` lays its message out).
MESSAGE_LEFT = 6
MESSAGE_GAP = 2
#: Lines of text the message may take.
MESSAGE_LINES = 2


def wrap_lines(text: str, metrics: QtGui.QFontMetrics, width: int, lines: int = MESSAGE_LINES) -> list[str]:
    """``text`` broken at its spaces into at most ``lines`` lines no wider than ``width`` pixels.

    What does not fit ends the last line as "…"; a word wider than a line
    is elided on its own line.
    """
    words = text.split(" ")
    out: list[str] = []
    current = ""
    for i, word in enumerate(words):
        trial = word if not current else f"{current} {word}"
        if not current or metrics.horizontalAdvance(trial) <= width:
            current = trial
            continue
        out.append(current)
        if len(out) == lines - 1:
            rest = " ".join(words[i:])
            out.append(metrics.elidedText(rest, Qt.ElideRight, width))
            return [metrics.elidedText(line, Qt.ElideRight, width) for line in out]
        current = word
    out.append(current)
    return [metrics.elidedText(line, Qt.ElideRight, width) for line in out]


class ElidingStatusBar(QtWidgets.QStatusBar):
    """A status bar whose message wraps on two lines and is elided past them, the whole text in a tooltip."""

    def __init__(self, parent=None):
        super().__init__(parent)
        self._permanent: list[QtWidgets.QWidget] = []
        self.messageChanged.connect(lambda _text: self.update())
        self.setMinimumHeight(MESSAGE_LINES * self.fontMetrics().lineSpacing() + 6)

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

    def shown_lines(self) -> list[str]:
        """The message's lines as drawn (:func:`wrap_lines`); none without a message."""
        text = self.currentMessage()
        return wrap_lines(text, self.fontMetrics(), self.message_rect().width()) if text else []

    def shown_message(self) -> str:
        """The message as drawn, its lines joined by spaces: the whole text, or its start and "…"."""
        return " ".join(self.shown_lines())

    def message_fits(self) -> bool:
        """Whether the message shown now (if any) fits its room whole."""
        return self.shown_message() == self.currentMessage()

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
        painter.drawText(self.message_rect(), Qt.AlignLeading | Qt.AlignVCenter, "\n".join(self.shown_lines()))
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
