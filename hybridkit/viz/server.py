"""A meshcat server that listens on the loopback interface only.

meshcat 0.3.2's ``ZMQWebSocketBridge`` binds its ZeroMQ socket to ``tcp://127.0.0.1`` but
starts its HTTP/WebSocket server with ``Application.listen(port)``, whose empty address means
*all interfaces*. :class:`LoopbackBridge` passes ``address="127.0.0.1"`` to that call (and
fixes ``wait``, see :meth:`LoopbackBridge.wait_for_websockets`).
Run ``python -m hybridkit.viz.server``: it prints ``zmq_url=...`` and ``web_url=...``.
"""

from __future__ import annotations

import os

import tornado.ioloop
import tornado.web
from meshcat.servers.zmqserver import (
    VIEWER_HTML,
    VIEWER_ROOT,
    StaticFileHandlerNoCache,
    WebSocketHandler,
    ZMQWebSocketBridge,
)

__all__ = ["HOST", "LoopbackBridge", "main"]

HOST = "127.0.0.1"


class _LoopbackApplication(tornado.web.Application):
    def listen(self, port, address=HOST, **kwargs):
        return super().listen(port, address=HOST, **kwargs)


class LoopbackBridge(ZMQWebSocketBridge):
    """meshcat's bridge with its web server bound to 127.0.0.1 (ZeroMQ already is)."""

    def __init__(self):
        super().__init__(zmq_url=None, host=HOST)

    def wait_for_websockets(self):
        """Reply to ``wait`` once a browser is connected. meshcat replies on the raw socket from
        a timer, which leaves the ZMQStream deaf to the next request; reply through it."""
        if self.websocket_pool:
            self.zmq_stream.send(b"ok")
        else:
            self.ioloop.call_later(0.1, self.wait_for_websockets)

    def make_app(self):
        """meshcat's routes (viewer files, WebSocket) on a loopback-only application."""
        return _LoopbackApplication([
            (r"/static/(.*)", StaticFileHandlerNoCache, {"path": VIEWER_ROOT,
                                                         "default_filename": VIEWER_HTML}),
            (r"/", WebSocketHandler, {"bridge": self})])


def main() -> None:
    """Serve until interrupted or until the process that started this one exits."""
    parent = os.getppid()
    bridge = LoopbackBridge()
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)

    def stop_if_orphaned():
        if os.getppid() != parent:
            bridge.ioloop.stop()

    tornado.ioloop.PeriodicCallback(stop_if_orphaned, 500).start()
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    main()
