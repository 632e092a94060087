"""A live meshcat server, only when asked for: bound to 127.0.0.1, ended by its pid.

meshcat 0.3.2's own server subprocess binds its zmq socket to 127.0.0.1 but its web server to
every interface, and ``Visualizer.close()`` raises. :func:`serve` instead starts this module as
the server process (``python -m rbsl_lab.viz.live``: meshcat's bridge with the web server bound
to 127.0.0.1), sends the animation's commands over zmq, and :meth:`LiveViewer.close` ends the
process it started, by its pid. Reach it from another machine with an SSH tunnel; or use the
standalone HTML (:mod:`rbsl_lab.viz.html`), which needs no server at all.
"""

from __future__ import annotations

import subprocess
import sys
from typing import Any

from rbsl_lab.viz.commands import Command

HOST = "127.0.0.1"


class _Lowered:
    """A prepared command dict in the shape meshcat's ``ViewerWindow.send`` expects."""

    def __init__(self, command: Command) -> None:
        self.command = command

    def lower(self) -> Command:
        return self.command


class LiveViewer:
    """A running meshcat server showing commands; open :attr:`url` in a browser.

    Args:
        commands: meshcat commands (e.g. :func:`rbsl_lab.viz.commands.animation_commands`).
        timeout: Seconds to wait for the server to start.
    """

    def __init__(self, commands: list[Command], timeout: float = 30.0) -> None:
        self.process = subprocess.Popen(
            [sys.executable, "-u", "-m", "rbsl_lab.viz.live"],
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        try:
            zmq_url = self._read("zmq_url=", timeout)
            self.url = self._read("web_url=", timeout)
            import meshcat

            self._vis: Any = meshcat.Visualizer(zmq_url=zmq_url)
            for c in commands:
                self._vis.window.send(_Lowered(c))
        except Exception:
            self.close()
            raise

    def _read(self, prefix: str, timeout: float) -> str:
        assert self.process.stdout is not None
        line = self.process.stdout.readline().decode().strip()
        if not line.startswith(prefix):
            raise RuntimeError(f"the meshcat server did not start (said {line!r})")
        return line[len(prefix) :]

    def send(self, commands: list[Command]) -> None:
        """Send more commands (a new animation, poses)."""
        for c in commands:
            self._vis.window.send(_Lowered(c))

    def close(self) -> None:
        """End the server process this viewer started (by its pid) and wait for it."""
        if self.process.poll() is None:
            self.process.kill()
        self.process.wait(timeout=10)

    def __enter__(self) -> LiveViewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def serve(commands: list[Command]) -> LiveViewer:
    """Start a live meshcat server bound to 127.0.0.1 showing ``commands``; close it when done."""
    return LiveViewer(commands)


def _main() -> None:
    """The server process: meshcat's zmq-websocket bridge with every socket on 127.0.0.1."""
    import tornado.web

    listen = tornado.web.Application.listen

    def local_listen(self: Any, port: int, address: str = HOST, **kwargs: Any) -> Any:
        return listen(self, port, address=HOST, **kwargs)

    tornado.web.Application.listen = local_listen  # type: ignore[method-assign,assignment]
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    bridge = ZMQWebSocketBridge(host=HOST)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    bridge.run()


if __name__ == "__main__":
    _main()
