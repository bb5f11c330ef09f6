"""Write the README's picture of the whole window (menus, panel, viewport, status bar) after the footprint demo.

    xvfb-run -a -s "-screen 0 1280x800x24" .venv/bin/python scripts/window_screenshot.py docs/screenshot.png

``curlsculpt gui --screenshot`` writes the viewport alone; this grabs the
window (Qt's ``QWidget.grab``, which includes the GL viewport under Xvfb).
The PNG is written atomically.
"""
from __future__ import annotations

import sys
import time

from PySide6 import QtCore, QtWidgets

from curlsculpt.app.window import MainWindow
from curlsculpt.core.geometry.io import write_atomically


def main(path: str) -> int:
    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication(sys.argv[:1])
    window = MainWindow(tool="sphere", target="slab")
    window.confirm_close = False
    window.resize(1200, 760)
    window.show()
    window.print_demo("footprint")
    start = time.time()
    while time.time() - start < 300:
        app.processEvents()
        if not (window.controller.playing or window.busy) and window.frames_drawn > 5:
            break
        time.sleep(0.01)
    else:
        print("the footprint demo did not finish in 300 s", file=sys.stderr)
        return 1
    for _ in range(50):                 # let the status bar and the fps label settle
        app.processEvents()
        time.sleep(0.02)
    window.tick()
    window.viewport.plotter.render()
    data = QtCore.QByteArray()
    buffer = QtCore.QBuffer(data)
    buffer.open(QtCore.QIODevice.WriteOnly)
    saved = window.grab().save(buffer, "PNG")
    window.close()
    if not saved:
        print(f"could not encode the window as PNG for {path}", file=sys.stderr)
        return 1
    write_atomically(path, lambda fh: fh.write(bytes(data)))
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 2:
        print("usage: window_screenshot.py OUT.png (the README's is docs/screenshot.png)", file=sys.stderr)
        sys.exit(2)
    sys.exit(main(sys.argv[1]))
