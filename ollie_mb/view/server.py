"""Meshcat's server (ZeroMQ + web) bound to one address, 127.0.0.1 unless asked.

meshcat-python 0.3.2's server listens for browsers on every interface
(``app.listen(port)``) while printing ``127.0.0.1``; this runs the same bridge
with its web server and its ZeroMQ socket bound to ``--host``.  Started as a
subprocess by :func:`ollie_mb.view.live.start_viewer`; prints ``zmq_url=...``
and ``web_url=...`` as Meshcat's own server does.
"""

from __future__ import annotations

import argparse
import sys


def _bridge_class():
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    class LocalBridge(ZMQWebSocketBridge):
        """The bridge, its web server listening on ``host`` only."""

        def make_app(self):
            app = super().make_app()
            listen = app.listen
            app.listen = lambda port, **kw: listen(port, address=self.host, **kw)
            return app

    return LocalBridge


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description="Meshcat server bound to one address")
    p.add_argument("--host", default="127.0.0.1")
    args = p.parse_args(argv)
    bridge = _bridge_class()(host=args.host)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
