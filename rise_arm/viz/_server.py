"""A Meshcat server bound to 127.0.0.1, run as a child process by :class:`rise_arm.viz.LiveView`.

meshcat's own server binds its web port on every interface; this one listens on 127.0.0.1
only, and survives a browser tab closed mid-run. It prints its two URLs, then goes quiet,
and exits when its stdin closes, so that it dies with the parent::

    python -m rise_arm.viz._server
"""

import os
import sys
import threading
import warnings

with warnings.catch_warnings():
    warnings.simplefilter("ignore", DeprecationWarning)
    from meshcat.servers.zmqserver import ZMQWebSocketBridge
    from tornado.websocket import WebSocketClosedError


class LoopbackBridge(ZMQWebSocketBridge):
    """meshcat's ZeroMQ-to-WebSocket bridge, on 127.0.0.1, counting browsers on request."""

    def make_app(self):
        app = super().make_app()
        listen = app.listen
        app.listen = lambda port, **options: listen(port, address="127.0.0.1", **options)
        return app

    def handle_zmq(self, frames):
        # How many browsers have the page open: meshcat's "wait" answers late, from a timer,
        # and can leave the ZeroMQ stream deaf to the next request.
        if frames[0] == b"browsers":
            self.zmq_socket.send(str(len(self.websocket_pool)).encode())
        else:
            super().handle_zmq(frames)

    def forward_to_websockets(self, frames):
        # meshcat's own raises on a tab closed mid-run, and then never answers the client.
        for websocket in list(self.websocket_pool):
            try:
                websocket.write_message(frames[2], binary=True)
            except WebSocketClosedError:
                self.websocket_pool.discard(websocket)


def _exit_with_parent() -> None:
    sys.stdin.buffer.read()
    os._exit(0)


def main() -> None:
    """Start the bridge, print ``zmq_url=`` and ``web_url=``, and serve until stdin closes."""
    bridge = LoopbackBridge(host="127.0.0.1")
    print("zmq_url=" + bridge.zmq_url, flush=True)
    print("web_url=" + bridge.web_url, flush=True)
    quiet = os.open(os.devnull, os.O_WRONLY)
    os.dup2(quiet, 1)
    os.dup2(quiet, 2)
    threading.Thread(target=_exit_with_parent, daemon=True).start()
    bridge.run()


if __name__ == "__main__":
    main()
