"""Serves any Python policy over openpi's websocket protocol, so the harness can reach it with
`--policy ws://HOST:PORT` from its own environment (its own CUDA, its own Python).

Wire format: openpi_client.msgpack_numpy (the `openpi-client` package's own module). On connect the
server sends its metadata; each binary frame is one observation, answered by `{"actions": (2, 9) array}`;
an exception in the policy is sent back as a text frame (the harness records it as the episode's failure
reason). openpi has no reset message: the policy is reset when an observation has step == 0.

One policy instance per connection: the class is imported once, and each connection (each harness
worker; connections are served in parallel threads) gets an instance of its own, constructed with the
--arg values, so one episode's `reset` never touches another's state. The first instance is constructed
at start (a constructor that fails, fails the server before it serves) and goes to the first connection;
every later connection constructs its own when it connects. A policy with heavy
weights can share them across its instances itself (e.g. a module-level cache its constructor fills once,
guarded by a lock); per-episode state belongs on the instance.

    python serve_policy.py --policy policy/examples/lift_ball_pointcloud.py:PointCloudLiftBall --port 8765

Environment (openpi-client pins numpy < 2): policy/examples/setup_server_env.sh DIR, then PYTHONPATH=DIR.
"""
import argparse
import importlib
import importlib.util
import os
import sys
import threading
import traceback

import numpy as np
import websockets.sync.server
from openpi_client import msgpack_numpy


def load_policy_class(spec):
    """The class `spec` names (PATH.py:ClassName or module.path:ClassName), imported once."""
    target, cls = spec.rsplit(":", 1)
    if target.endswith(".py"):
        s = importlib.util.spec_from_file_location("served_policy", os.path.abspath(target))
        mod = importlib.util.module_from_spec(s)
        s.loader.exec_module(mod)
    else:
        mod = importlib.import_module(target)
    return getattr(mod, cls)


def parse_value(v):
    for f in (int, float):
        try:
            return f(v)
        except ValueError:
            pass
    return {"true": True, "false": False}.get(v.lower(), v)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--policy", required=True, help="PATH.py:ClassName or module.path:ClassName")
    ap.add_argument("--arg", action="append", default=[], help="constructor argument key=value")
    ap.add_argument("--host", default="127.0.0.1")
    ap.add_argument("--port", type=int, default=8765, help="0 picks a free port (printed on the first line)")
    args = ap.parse_args()
    kwargs = dict((k, parse_value(v)) for k, v in (a.split("=", 1) for a in args.arg))
    policy_class = load_policy_class(args.policy)
    metadata = {"policy": args.policy, "args": kwargs, "protocol": "openpi-msgpack-numpy"}
    spare, spare_lock = [policy_class(**kwargs)], threading.Lock()

    def new_policy():
        with spare_lock:
            if spare:
                return spare.pop()
        return policy_class(**kwargs)

    def handle(ws):
        # This connection's own instance (see the module's docstring); a constructor that raises closes
        # the connection with its error, which the harness reports.
        try:
            policy = new_policy()
        except Exception as e:
            ws.close(code=1011, reason=f"cannot construct {args.policy}: {type(e).__name__}: {e}"[:120])
            raise
        ws.send(msgpack_numpy.packb(metadata))
        for message in ws:
            try:
                obs = msgpack_numpy.unpackb(message)
                if int(obs["step"]) == 0:
                    policy.reset(obs["task"], obs["instruction"])
                action = np.asarray(policy.act(obs), dtype=np.float64)
                ws.send(msgpack_numpy.packb({"actions": action}))
            except Exception as e:  # the client records it as the episode's failure reason
                tb = traceback.extract_tb(e.__traceback__)
                where = f" at {os.path.basename(tb[-1].filename)}:{tb[-1].lineno}" if tb else ""
                ws.send(f"{type(e).__name__}: {e}{where}")

    with websockets.sync.server.serve(handle, args.host, args.port, compression=None, max_size=None) as server:
        port = server.socket.getsockname()[1]
        print(f"serving {args.policy} on ws://{args.host}:{port}", flush=True)
        server.serve_forever()


if __name__ == "__main__":
    sys.exit(main())
