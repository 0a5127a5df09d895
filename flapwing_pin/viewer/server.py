"""A meshcat server that listens on the loopback interface only.

meshcat's own server (``python -m meshcat.servers.zmqserver``, which ``meshcat.Visualizer()``
starts) puts ``127.0.0.1`` in its URL but binds its web port on every interface
(docs/rulings.md F4; checked in tests/test_viewer.py). :class:`LoopbackBridge` is meshcat's
bridge with the web port bound to ``127.0.0.1`` as well as the ZeroMQ port; :func:`start_server`
runs it in a child process (``python -m flapwing_pin.viewer``) and :class:`ServerProcess` stops it.
"""

from __future__ import annotations

import argparse
import ctypes
import os
import selectors
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass

from ..errors import FlapwingError

LOOPBACK = "127.0.0.1"
PR_SET_PDEATHSIG = 1  # prctl option (linux/prctl.h)
START_TIMEOUT = 30.0  # [s] for the child to bind its ports and print its URLs
PARENT_POLL_MS = 1000  # [ms] between two checks that the parent is still alive


class ViewerServerError(FlapwingError, RuntimeError):
    """The meshcat server could not be started, reached or stopped."""


@dataclass
class ServerProcess:
    """A running loopback meshcat server: its child process and its two URLs."""

    process: subprocess.Popen
    zmq_url: str  # tcp://127.0.0.1:<port>, for meshcat.Visualizer(zmq_url=...)
    web_url: str  # http://127.0.0.1:<port>/static/, for a browser
    log: object  # the temporary file that receives the child's stderr

    @property
    def pid(self) -> int:
        """Process id of the server."""
        return self.process.pid

    @property
    def running(self) -> bool:
        """Whether the child process is still alive."""
        return self.process.poll() is None

    def stop(self, timeout: float = 5.0) -> int:
        """Stop the server (SIGTERM, then SIGKILL after ``timeout`` [s]); return its exit code."""
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(timeout)
        for stream in (self.process.stdout, self.log):
            if stream is not None and not stream.closed:
                stream.close()
        return self.process.returncode


def start_server(web_port: int | None = None, timeout: float = START_TIMEOUT) -> ServerProcess:
    """Start :func:`main` in a child process and wait until it listens.

    Parameters
    ----------
    web_port
        Port of the web server; default: the first free one from 7000 on (meshcat's rule).
    timeout
        How long to wait for the child to report its URLs [s].

    Raises
    ------
    ViewerServerError
        If the child exits or stays silent for ``timeout`` seconds.
    """
    args = [sys.executable, "-u", "-m", "flapwing_pin.viewer",
            "--parent-pid", str(os.getpid())]
    if web_port is not None:
        args += ["--web-port", str(int(web_port))]
    log = tempfile.TemporaryFile(mode="w+b")
    # A new session keeps a Ctrl-C in the terminal from reaching the server before we stop it;
    # the parent-death signal stops it the moment we die, however we die (SIGKILL included).
    process = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=log, stdin=subprocess.DEVNULL,
                               start_new_session=True, preexec_fn=_die_with_parent)
    urls = {}
    deadline = time.monotonic() + timeout
    with selectors.DefaultSelector() as selector:
        selector.register(process.stdout, selectors.EVENT_READ)
        while len(urls) < 2:
            remaining = deadline - time.monotonic()
            if remaining <= 0 or process.poll() is not None or not selector.select(remaining):
                break
            line = process.stdout.readline().decode("utf-8", "replace").strip()
            if not line:
                continue
            key, _, value = line.partition("=")
            if key in ("zmq_url", "web_url"):
                urls[key] = value
    if len(urls) < 2:
        server = ServerProcess(process, "", "", log)
        code = server.stop()
        log_text = _read_log(log)
        raise ViewerServerError(
            f"the meshcat server did not start within {timeout:g} s (exit code {code}): "
            f"{log_text or 'no output'}"
        )
    return ServerProcess(process, urls["zmq_url"], urls["web_url"], log)


def _die_with_parent() -> None:
    """In the child, before exec: ask Linux to send SIGTERM when the parent dies.

    Elsewhere the child's own poll of its parent (``--parent-pid``) does the same, a little
    later.
    """
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
    except (OSError, AttributeError):
        pass


def _read_log(log) -> str:
    if log.closed:
        return ""
    log.seek(0)
    return log.read().decode("utf-8", "replace").strip()[-2000:]


def live_page() -> str:
    """The meshcat viewer page with our legend and time readout (:mod:`.overlay`) added."""
    from meshcat.servers.zmqserver import VIEWER_HTML, VIEWER_ROOT

    from .overlay import overlay

    with open(os.path.join(VIEWER_ROOT, VIEWER_HTML), encoding="utf-8") as fh:
        page = fh.read()
    tail = page.rfind("</body>")
    return page[:tail] + overlay() + page[tail:]


def _bridge_class():
    # Imported here: tornado and the bridge are needed in the server process only.
    import tornado.web
    import umsgpack
    from meshcat.servers.tree import find_node
    from meshcat.servers.zmqserver import (
        VIEWER_ROOT,
        StaticFileHandlerNoCache,
        WebSocketHandler,
        ZMQWebSocketBridge,
    )
    from tornado.websocket import WebSocketClosedError

    page = live_page()

    class LivePage(tornado.web.RequestHandler):
        def get(self):
            self.set_header("Cache-Control", "no-store")
            self.set_header("Content-Type", "text/html; charset=utf-8")
            self.write(page)

    class LoopbackBridge(ZMQWebSocketBridge):
        """meshcat's ZeroMQ–WebSocket bridge with its web port bound to ``127.0.0.1`` only."""

        def __init__(self, port: int | None = None):
            super().__init__(host=LOOPBACK, port=port)

        def make_app(self):
            app = tornado.web.Application([
                (r"/static/(?:index\.html)?", LivePage),
                (r"/static/(.*)", StaticFileHandlerNoCache, {"path": VIEWER_ROOT}),
                (r"/", WebSocketHandler, {"bridge": self}),
            ])
            listen = app.listen

            def listen_on_loopback(port, address=None, **kwargs):
                return listen(port, address=LOOPBACK, **kwargs)

            app.listen = listen_on_loopback
            return app

        def wait_for_websockets(self):
            # meshcat answers "wait" on the raw socket from a timer, outside the stream's
            # handler: the stream is not told, and the next request is never read. Answering
            # through the stream keeps its event loop in step.
            if self.websocket_pool:
                self.zmq_stream.send(b"ok")
            else:
                self.ioloop.call_later(0.1, self.wait_for_websockets)

        def handle_zmq(self, frames):
            super().handle_zmq(frames)
            # meshcat keeps every set_property a node ever got, to replay to a new browser; a
            # live readout set 30 times a second would grow without bound. The last value of
            # each property is all a browser needs.
            if frames[0] == b"set_property" and len(frames) == 3:
                path = [p for p in frames[1].decode("utf-8").split("/") if p]
                node = find_node(self.tree, path)
                latest = {umsgpack.unpackb(data)["property"]: data for data in node.properties}
                node.properties = list(latest.values())

        def forward_to_websockets(self, frames):
            # tornado raises WebSocketClosedError for a websocket that is closing but whose
            # close callback has not run yet; meshcat's own loop would then end the command
            # without its ZeroMQ reply, and the client would hang.
            _, _, data = frames
            for websocket in list(self.websocket_pool):
                try:
                    websocket.write_message(data, binary=True)
                except WebSocketClosedError:
                    continue

    return LoopbackBridge


def main(argv=None) -> int:
    """Run a loopback meshcat server until SIGTERM or SIGINT; print its URLs first."""
    parser = argparse.ArgumentParser(
        prog="python -m flapwing_pin.viewer",
        description="Serve the meshcat viewer on 127.0.0.1 only (web and ZeroMQ ports).",
    )
    parser.add_argument("--web-port", type=int, default=None,
                        help="web port (default: the first free one from 7000 on)")
    parser.add_argument("--parent-pid", type=int, default=None,
                        help="exit when this process (the one that started us) is gone")
    args = parser.parse_args(argv)
    bridge = _bridge_class()(port=args.web_port)

    def stop(signum, frame):
        bridge.ioloop.add_callback_from_signal(bridge.ioloop.stop)

    if args.parent_pid is not None:
        from tornado.ioloop import PeriodicCallback

        def stop_if_orphaned():
            # A parent killed without its cleanup (SIGKILL, SIGTERM) must not leave us running.
            if os.getppid() != args.parent_pid:
                bridge.ioloop.stop()

        PeriodicCallback(stop_if_orphaned, PARENT_POLL_MS).start()

    # Installed before the URLs are printed: a parent may stop us as soon as it reads them.
    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    print(f"zmq_url={bridge.zmq_url}")
    print(f"web_url={bridge.web_url}")
    sys.stdout.flush()
    # Later chatter (meshcat prints connection errors to stdout) goes to the log, so an unread
    # pipe can never fill up and block the server.
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())
    bridge.run()
    return 0
