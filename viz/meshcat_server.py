"""A Meshcat server that listens on 127.0.0.1 only.

meshcat 0.3.2's own server (``meshcat.servers.zmqserver``) binds its web
server to every interface whatever host it is given. This entry point runs
the same ZMQ/websocket bridge with the web server bound to 127.0.0.1 (its
ZMQ socket already is). Run as ``python -m kneewalker.viz.meshcat_server [--port N]``;
it prints ``zmq_url=...`` and ``web_url=...`` lines, as meshcat's does.
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import ctypes.util
import os
import signal
import sys

HOST = "127.0.0.1"
PR_SET_PDEATHSIG = 1


def _end_with_parent(parent: int) -> None:
    """Let the kernel end this server when the process that started it ends, however it ends (Linux)."""
    with contextlib.suppress(OSError, AttributeError):
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    if os.getppid() != parent:  # the parent was gone before the request took effect
        sys.exit(0)


def main(argv: list[str] | None = None) -> int:
    """Run a Meshcat server on 127.0.0.1 (``--port``), until the ``--parent`` process ends."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--port", type=int, default=None, help="web port (default: first free from 7000)")
    parser.add_argument("--parent", type=int, default=None, help="end when this process ends (its pid)")
    args = parser.parse_args(argv)
    if args.parent is not None:
        _end_with_parent(args.parent)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))

    from meshcat.servers import zmqserver

    class LocalBridge(zmqserver.ZMQWebSocketBridge):
        def make_app(self):
            app = super().make_app()
            listen = app.listen

            def listen_local(port, *a, **kw):
                kw["address"] = HOST
                return listen(port, *a, **kw)

            app.listen = listen_local
            return app

    try:
        bridge = LocalBridge(host=HOST, port=args.port)
    except OSError as exc:
        print(f"error=port {args.port} on {HOST} is not available ({exc.strerror or exc})", flush=True)
        return 2
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    with contextlib.suppress(KeyboardInterrupt):
        bridge.run()
    return 0


if __name__ == "__main__":
    sys.exit(main())
