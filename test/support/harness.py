# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The ROS test environment and process harness (used by test/conftest.py's fixtures).

Importing this module sets, in ``os.environ`` (before any rclpy.init in this process):

* ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` -- no DDS traffic off loopback.
* ``ROS_DOMAIN_ID`` -- one domain per test process: the value already in the environment,
  else 57; under pytest-xdist, worker ``gwN`` takes that value + N x :data:`DOMAINS_PER_WORKER`.
  Every node a test starts and every probe use it.
* ``ROS_LOG_DIR`` -- a temporary directory (removed at exit), ``AMENT_PREFIX_PATH`` =
  ``sys.prefix`` (the venv is an ament prefix), ``FASTRTPS_DEFAULT_PROFILES_FILE`` =
  ``config/fastdds_profile.xml`` when it exists, ``PYTHONPATH`` starting with the repo root.

:class:`ProcessHarness` starts node processes (``python -m module --ros-args -r __ns:=<ns>
-r /clock:=<ns>/clock ...``, the plant nodes through :meth:`ProcessHarness.plant`) and stops
every one of them, by PID, at teardown; :class:`RosProbe` is a node in the test process (own
rclpy Context) with publish/subscribe helpers, event waits (``spin_until``, ``wait_matched``)
and service calls.
"""


import atexit
import itertools
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[2]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

DEFAULT_DOMAIN_ID = 57
#: Domains of one test process: its session domain and the worker slots above it (escvs-sweep
#: --jobs). Under pytest-xdist each worker (gw0, gw1, ...) takes its own block of this size.
DOMAINS_PER_WORKER = 5
_XDIST_WORKER = os.environ.get("PYTEST_XDIST_WORKER", "")
SESSION_DOMAIN_ID = (int(os.environ.get("ROS_DOMAIN_ID", DEFAULT_DOMAIN_ID))
                     + (DOMAINS_PER_WORKER * int(_XDIST_WORKER[2:]) if _XDIST_WORKER.startswith("gw") else 0))
FASTDDS_PROFILE = REPO / "config" / "fastdds_profile.xml"
_LOG_DIR = tempfile.mkdtemp(prefix="escvs_test_roslog_")
atexit.register(shutil.rmtree, _LOG_DIR, True)

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ["ROS_DOMAIN_ID"] = str(SESSION_DOMAIN_ID)
os.environ["ROS_LOG_DIR"] = _LOG_DIR
os.environ["AMENT_PREFIX_PATH"] = os.pathsep.join(
    [sys.prefix] + [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)
                    if p and p != sys.prefix])
if FASTDDS_PROFILE.exists():
    os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(FASTDDS_PROFILE)

#: Seconds to wait for a node process to come up and match (first start may compile numba).
START_TIMEOUT_S = 30.0

#: The plant node package: ``python -m plant_sims.nodes <plant> --ros-args ...``.
PLANT_MODULE = "plant_sims.nodes"


def make_ros_env(domain_id: int | None = None) -> dict[str, str]:
    """Environment for a ROS child process of this test session."""
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["ROS_DOMAIN_ID"] = str(SESSION_DOMAIN_ID if domain_id is None else int(domain_id))
    env["ROS_LOG_DIR"] = _LOG_DIR
    env["AMENT_PREFIX_PATH"] = os.environ["AMENT_PREFIX_PATH"]
    paths = [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p and p != str(REPO)]
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), *paths])
    env["PYTHONUNBUFFERED"] = "1"
    env.setdefault("RCUTILS_COLORIZED_OUTPUT", "0")
    if FASTDDS_PROFILE.exists():
        env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(FASTDDS_PROFILE)
    return env


# ---------------------------------------------------------------------------------------------
# process harness

#: Every process started by any harness of this session (safety net at exit).
_ALL_PROCS: list[subprocess.Popen] = []


#: SIGINT grace of the harness [s]. A wait bound, not a speed claim: an idle node exits in ~1 s of
#: wall time, but a clean exit needs about that much CPU, and at load ~10 on the 2 cores (a busy
#: loop plus other suites) a controller took 6.5-7.4 s -- a 5 s grace then SIGTERMed it (-15).
STOP_GRACE_S = 20.0


def stop_process(p: subprocess.Popen, *, timeout: float = STOP_GRACE_S) -> int | None:
    """Stop one process we started: SIGINT, wait; SIGTERM, wait; SIGKILL. Returns its exit code."""
    if p.poll() is not None:
        return p.returncode
    for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
        try:
            p.send_signal(sig)              # by PID: only this child
        except ProcessLookupError:
            break
        try:
            return p.wait(timeout=wait)
        except subprocess.TimeoutExpired:
            continue
    return p.poll()


@atexit.register
def _kill_leftovers() -> None:
    for p in _ALL_PROCS:
        stop_process(p, timeout=2.0)


class ProcessHarness:
    """Starts node processes for one test and guarantees they are stopped afterwards."""

    def __init__(self, workdir: Path, namespace: str, env: Mapping[str, str]) -> None:
        self.workdir = workdir
        self.namespace = namespace
        self.env = dict(env)
        self.procs: list[subprocess.Popen] = []
        self._files: list[Any] = []

    def __call__(self, args: Sequence[str], env: Mapping[str, str] | None = None, *,
                 name: str | None = None) -> subprocess.Popen:
        """Start ``args``; stdout/stderr go to files (``p.stdout_path``, ``p.stderr_path``)."""
        i = len(self.procs)
        label = name or Path(str(args[2] if len(args) > 2 else args[0])).name.replace(".", "_")
        out_path = self.workdir / f"{i:02d}_{label}.stdout"
        err_path = self.workdir / f"{i:02d}_{label}.stderr"
        out = open(out_path, "wb")
        err = open(err_path, "wb")
        self._files += [out, err]
        p = subprocess.Popen(list(args), env=dict(self.env if env is None else env),
                             stdout=out, stderr=err, stdin=subprocess.DEVNULL, cwd=str(REPO))
        p.stdout_path = out_path  # type: ignore[attr-defined]
        p.stderr_path = err_path  # type: ignore[attr-defined]
        self.procs.append(p)
        _ALL_PROCS.append(p)
        return p

    spawn = __call__

    def node_args(self, module: str, *ros_args: str, clock: bool = True) -> list[str]:
        """``python -m module --ros-args -r __ns:=<ns> [-r /clock:=<ns>/clock] ros_args...``."""
        args = [sys.executable, "-m", module, "--ros-args", "-r", f"__ns:={self.namespace}"]
        if clock:
            args += ["-r", f"/clock:={self.namespace}/clock"]
        return args + list(ros_args)

    def plant_args(self, system: str, *ros_args: str, clock: bool = True) -> list[str]:
        """``python -m plant_sims.nodes <system> --ros-args -r __ns:=<ns> ... ros_args...``."""
        args = self.node_args(PLANT_MODULE, *ros_args, clock=clock)
        args.insert(3, system)
        return args

    def plant(self, system: str, *ros_args: str, env: Mapping[str, str] | None = None,
              clock: bool = True, name: str | None = None) -> subprocess.Popen:
        """Start the plant node ``system`` (``quadcopter``, ``satellite``, ``unicycle``, ``mujoco``)."""
        return self(self.plant_args(system, *ros_args, clock=clock), env, name=name or system)

    def ns_params(self, path: str | Path) -> Path:
        """Copy of a params file whose sections also apply in this test's namespace.

        rcl matches a section key ``quadcopter_sim:`` (or ``/quadcopter_sim:``) only against a
        node in the root namespace; the copy (in the test's tmp dir) uses ``/**/quadcopter_sim:``.
        ``/**`` sections and keys that already contain a namespace are kept as they are.
        """
        import yaml

        src = Path(path)
        doc = yaml.safe_load(src.read_text()) or {}
        out = {}
        for key, section in doc.items():
            k = str(key)
            name = k[1:] if k.startswith("/") else k
            out[k if (k.startswith("/**") or "/" in name) else f"/**/{name}"] = section
        dst = self.workdir / f"ns_{src.name}"
        dst.write_text(yaml.safe_dump(out, default_flow_style=None, sort_keys=False))
        return dst

    def node(self, module: str, *ros_args: str, env: Mapping[str, str] | None = None,
             clock: bool = True) -> subprocess.Popen:
        """Start a node module in this test's namespace."""
        return self(self.node_args(module, *ros_args, clock=clock), env,
                    name=module.rsplit(".", 1)[-1])

    @staticmethod
    def stderr(p: subprocess.Popen) -> str:
        return Path(p.stderr_path).read_text(errors="replace")  # type: ignore[attr-defined]

    @staticmethod
    def stdout(p: subprocess.Popen) -> str:
        return Path(p.stdout_path).read_text(errors="replace")  # type: ignore[attr-defined]

    def wait_stderr(self, p: subprocess.Popen, text: str, timeout: float = START_TIMEOUT_S) -> bool:
        """Wait until ``text`` appears in the process's stderr (False on timeout or exit)."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if text in self.stderr(p):
                return True
            if p.poll() is not None:
                return text in self.stderr(p)
            time.sleep(0.05)
        return False

    def wait_exit(self, p: subprocess.Popen, timeout: float = START_TIMEOUT_S) -> int:
        """Wait for the process to exit by itself; returns its exit code."""
        return p.wait(timeout=timeout)

    def assert_config_error(self, p: subprocess.Popen, words: Sequence[str]) -> str:
        """``p`` exits with code 2 and exactly one ``error:`` line containing every word, no traceback."""
        assert self.wait_exit(p) == 2
        err = self.stderr(p)
        lines = [ln for ln in err.splitlines() if ln.startswith("error:")]
        assert len(lines) == 1, err
        for w in words:
            assert w in lines[0], lines[0]
        assert "Traceback" not in err
        return err

    def stop(self, p: subprocess.Popen, timeout: float = STOP_GRACE_S) -> int | None:
        """Stop ``p`` now (SIGINT first) and return its exit code."""
        return stop_process(p, timeout=timeout)

    def cleanup(self) -> None:
        for p in reversed(self.procs):
            stop_process(p)
        for f in self._files:
            f.close()





# ---------------------------------------------------------------------------------------------
# in-test probe node


class Collector:
    """Messages received on one subscription, with their monotonic arrival times [ns]."""

    def __init__(self) -> None:
        self.msgs: list[Any] = []
        self.arrival_ns: list[int] = []
        self.sub = None

    def __call__(self, msg: Any) -> None:
        self.msgs.append(msg)
        self.arrival_ns.append(time.monotonic_ns())

    def __len__(self) -> int:
        return len(self.msgs)

    @property
    def last(self) -> Any:
        return self.msgs[-1] if self.msgs else None

    def clear(self) -> None:
        self.msgs.clear()
        self.arrival_ns.clear()


class RosProbe:
    """A node in the test process, on its own rclpy Context."""

    _ids = itertools.count()

    def __init__(self, namespace: str, domain_id: int | None = None) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.experimental import EventsExecutor

        self.namespace = namespace
        self.context = Context()
        rclpy.init(context=self.context,
                   domain_id=SESSION_DOMAIN_ID if domain_id is None else domain_id)
        self.node = rclpy.create_node(f"probe_{os.getpid()}_{next(self._ids)}",
                                      namespace=namespace, context=self.context)
        self.executor = EventsExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._clock_pub = None
        # one client per service, kept: a new client per call races the server's discovery of its
        # response reader, and under load a response sent before that match is lost (a storm of
        # 120 parameter calls, each with a new client, lost one on a fresh clone with a busy loop)
        self._clients: dict[tuple[Any, str], Any] = {}

    # ------------------------------------------------------------------ endpoints
    def publisher(self, msg_type, topic: str, qos=None):
        from escvs_ros.ros.qos import J_QOS

        return self.node.create_publisher(msg_type, topic, J_QOS if qos is None else qos)

    def subscribe(self, msg_type, topic: str, qos=None) -> Collector:
        from escvs_ros.ros.qos import J_QOS

        c = Collector()
        c.sub = self.node.create_subscription(msg_type, topic, c, J_QOS if qos is None else qos)
        return c

    def publish_clock(self, t_ns: int) -> None:
        """Publish rosgraph_msgs/Clock on ``<ns>/clock`` (what the nodes' /clock is remapped to)."""
        from rosgraph_msgs.msg import Clock

        from escvs_ros.ros.clock import set_stamp

        if self._clock_pub is None:
            self._clock_pub = self.node.create_publisher(Clock, f"{self.namespace}/clock", 10)
        m = Clock()
        set_stamp(m.clock, t_ns)
        self._clock_pub.publish(m)

    @property
    def clock_publisher(self):
        if self._clock_pub is None:
            from rosgraph_msgs.msg import Clock

            self._clock_pub = self.node.create_publisher(Clock, f"{self.namespace}/clock", 10)
        return self._clock_pub

    # ------------------------------------------------------------------ spinning
    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=min(0.01, max(0.0, end - time.monotonic())))

    def spin_until(self, cond: Callable[[], bool], timeout: float = START_TIMEOUT_S,
                   poll: Callable[[], None] | None = None) -> bool:
        """spin_once until ``cond()`` is true; ``poll()`` is called once per iteration."""
        end = time.monotonic() + timeout
        while True:
            if cond():
                return True
            if time.monotonic() >= end:
                return False
            if poll is not None:
                poll()
            self.executor.spin_once(timeout_sec=0.01)

    def wait_matched(self, *endpoints, timeout: float = START_TIMEOUT_S) -> bool:
        """Wait until every publisher has a subscriber and every subscription a publisher."""
        def matched() -> bool:
            for e in endpoints:
                e = getattr(e, "sub", e)
                n = e.get_subscription_count() if hasattr(e, "get_subscription_count") \
                    else e.get_publisher_count()
                if n < 1:
                    return False
            return True
        return self.spin_until(matched, timeout)

    # ------------------------------------------------------------------ parameters
    def call(self, srv_type, name: str, request, timeout: float = 10.0,
             poll: Callable[[], None] | None = None, *, idempotent: bool = False):
        """Call a service of a remote node (relative name in this namespace); ``poll()`` (e.g. a
        J feeder's) keeps running while waiting for the service and its answer.

        ``idempotent``: the request changes nothing when repeated (enable, get/set the same
        parameters), so one that got no answer within ``timeout`` is sent once more. A client's
        first requests race the server's discovery of the client's response reader, and under load
        the server can answer before that match: the answer is lost although the request was
        served (seen on fresh clones with a busy loop: ~/enable right after a controller start,
        one set_parameters of 120)."""
        cli = self._clients.get((srv_type, name))
        if cli is None:
            cli = self._clients[(srv_type, name)] = self.node.create_client(srv_type, name)
        if not self.spin_until(cli.service_is_ready, timeout, poll=poll):
            raise TimeoutError(f"service {name} not available")
        for _ in range(2 if idempotent else 1):
            fut = cli.call_async(request)
            if self.spin_until(fut.done, timeout, poll=poll):
                return fut.result()
            cli.remove_pending_request(fut)
        raise TimeoutError(f"service {name} did not answer")

    def set_parameters(self, node: str, params: Mapping[str, Any], *, atomic: bool = False,
                       timeout: float = 10.0):
        """Set parameters of a remote node (relative name in this namespace); returns results."""
        from rcl_interfaces.srv import SetParameters, SetParametersAtomically
        from rclpy.parameter import Parameter

        msgs = [Parameter(k, value=v).to_parameter_msg() for k, v in params.items()]
        if atomic:
            req = SetParametersAtomically.Request(parameters=msgs)
            return [self.call(SetParametersAtomically, f"{node}/set_parameters_atomically", req,
                              timeout, idempotent=True).result]
        req = SetParameters.Request(parameters=msgs)
        return list(self.call(SetParameters, f"{node}/set_parameters", req, timeout, idempotent=True).results)

    def get_parameters(self, node: str, names: Sequence[str], timeout: float = 10.0) -> dict:
        from rcl_interfaces.srv import GetParameters
        from rclpy.parameter import parameter_value_to_python

        res = self.call(GetParameters, f"{node}/get_parameters",
                        GetParameters.Request(names=list(names)), timeout, idempotent=True)
        return {n: parameter_value_to_python(v) for n, v in zip(names, res.values)}

    def close(self) -> None:
        import rclpy

        try:
            self.executor.remove_node(self.node)
            self.executor.shutdown()
        except Exception:  # noqa: BLE001
            pass
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


