"""The C backend's threads= keyword: large batches split across threads, results
bit-identical whatever the thread count, the same LinAlgError, checked values."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from eomgen import codegen
from eomgen.codegen import BuildError
from eomgen import load_robot
from eomgen.derive.export import generate
from tests.conftest import DATA, REPO, states

pytestmark = [pytest.mark.cc, pytest.mark.skipif(
    not any(shutil.which(c) for c in ("cc", "gcc", "clang")), reason="no C compiler on PATH")]

# a batch gets one thread per MIN_CHUNK states
MIN_CHUNK = int(re.search(r"#define MIN_CHUNK (\d+)", (
    REPO / "codegen" / "templates" / "c" / "binding.c.jinja").read_text()).group(1))
# room for 7 threads, and a length that is no multiple of the threads' pieces or of LANES
COUNT = 7 * MIN_CHUNK + 13
THREADS = (1, 2, 3, 7)


@pytest.fixture(scope="module")
def puma_folder(tmp_path_factory):
    folder, _ = generate(load_robot("puma560"), tmp_path_factory.mktemp("threads-puma"),
                         backend="c")
    return folder


@pytest.fixture(scope="module")
def puma(puma_folder):
    return load_robot("puma560"), codegen.load(puma_folder, backend="c")


@pytest.fixture(scope="module")
def planar(tmp_path_factory):
    """The symbolic planar 2R: every function takes `params` last."""
    folder, _ = generate(load_robot(str(DATA / "planar2r_symbolic.toml")),
                         tmp_path_factory.mktemp("threads-planar"), backend="c")
    return folder, codegen.load(folder, backend="c")


def _arguments(robot, gen, count, seed):
    q, qd, qdd = states(robot, count=count, seed=seed)
    tau = gen.inverse_dynamics(q, qd, qdd, threads=1) + 1.0
    return {"M": (q,), "dynamics": (q, qd), "inverse_dynamics": (q, qd, qdd),
            "forward_dynamics": (q, qd, tau)}


def _results(x):
    return x if isinstance(x, tuple) else (x,)


def _fresh(f, args, threads, like):
    """f(*args, threads=threads), called right after freeing NaN-filled arrays the sizes of
    `like`'s results: a state no thread writes then shows (the allocator hands that memory
    back, or fresh zero pages), rather than keeping the right number a previous call left
    in the same memory."""
    poison = [np.full(r.shape, np.nan) for r in _results(like)]
    del poison
    return f(*args, threads=threads)


def _equal(a, b):
    a, b = _results(a), _results(b)
    return len(a) == len(b) and all(x.shape == y.shape and np.array_equal(x, y)
                                    for x, y in zip(a, b))


@pytest.mark.parametrize("fn", ["M", "forward_dynamics", "dynamics"])
def test_out_on_a_batch_split_across_threads(puma, fn):
    """out= on a batch that three threads share: every state written, into out (NaN
    first, so a state no thread writes shows), equal to the one-thread result."""
    robot, gen = puma
    args = _arguments(robot, gen, COUNT, seed=38)[fn]
    f = getattr(gen, fn)
    want = f(*args, threads=1)
    out = tuple(np.full(r.shape, np.nan) for r in _results(want))
    got = f(*args, threads=3, out=out if isinstance(want, tuple) else out[0])
    assert all(g is o for g, o in zip(_results(got), out))
    assert _equal(got, want)


@pytest.mark.parametrize("fn", ["inverse_dynamics", "M", "forward_dynamics", "dynamics"])
def test_threads_bit_identical(puma, fn):
    robot, gen = puma
    args = _arguments(robot, gen, COUNT, seed=31)[fn]
    f = getattr(gen, fn)
    want = f(*args, threads=1)
    for threads in THREADS + (None,):
        assert _equal(_fresh(f, args, threads, want), want), (fn, threads)
    assert _equal(f(*args), want), fn
    # every state is the single-state function's to rounding (the batch runs in SIMD
    # lanes, tests/test_lanes.py), wherever the threads' pieces begin and end
    for i in range(COUNT):
        one = f(*(a[i] for a in args))
        assert all(np.abs(w[i] - o).max() <= 1e-14 * np.abs(o).max()
                   for w, o in zip(_results(want), _results(one))), (fn, i)


@pytest.mark.parametrize("shapes", [
    ((COUNT, 6), (6,), (1, 6)),                  # broadcast along the batch axis
    ((3, 5000, 6), (5000, 6), (3, 1, 6)),        # two batch axes
])
def test_threads_broadcasting(puma, shapes):
    """The per-state loop with broadcasting offsets, threaded, is the contiguous batch."""
    _, gen = puma
    rng = np.random.default_rng(32)
    q, qd, qdd = (rng.uniform(-1, 1, shape) for shape in shapes)
    full = [np.ascontiguousarray(np.broadcast_to(a, shapes[0])) for a in (q, qd, qdd)]
    want = gen.inverse_dynamics(*full, threads=1)
    tau = want + 1.0
    wants = {"inverse_dynamics": ((q, qd, qdd), want),
             "dynamics": ((q, qd), gen.dynamics(*full[:2], threads=1)),
             "forward_dynamics": ((q, qd, tau), gen.forward_dynamics(*full[:2], tau, threads=1))}
    for fn, (args, expected) in wants.items():
        for threads in THREADS + (None,):
            got = _fresh(getattr(gen, fn), args, threads, expected)
            assert _equal(got, expected), (fn, threads)


def _singular_params(gen, count, at):
    """Per-state parameters of the planar 2R, with m2 = I2 = 0 (a singular M) at `at`."""
    values = {"g": 9.81, "l1": 1.0, "m1": 2.0, "lc1": 0.5, "I1": 0.2, "l2": 0.8, "m2": 1.5,
              "lc2": 0.4, "I2": 0.1}
    params = np.tile([values[p] for p in gen.param_names], (count, 1))
    for p in ("m2", "I2"):
        params[at, gen.param_names.index(p)] = 0.0
    return params


@pytest.mark.parametrize("broadcast", [False, True])
def test_a_singular_state_in_a_batch_below_min_lanes(planar, broadcast):
    """Fewer than MIN_LANES states, without and with a broadcast argument (the binding's
    two single-state loops): a singular state raises, the others are the one-state
    results."""
    _, gen = planar
    count, at = 3, 1
    params = _singular_params(gen, count, at)
    rng = np.random.default_rng(39)
    q = rng.uniform(-1, 1, (count, 2))
    qd, tau = (rng.uniform(-1, 1, 2) if broadcast else rng.uniform(-1, 1, (count, 2))
               for _ in range(2))
    with pytest.raises(np.linalg.LinAlgError, match="forward_dynamics: M is singular"):
        gen.forward_dynamics(q, qd, tau, params)
    for k in (0, 2):
        one = gen.forward_dynamics(q[k], qd if broadcast else qd[k], tau if broadcast else tau[k],
                                   params[k])
        params_ok = np.delete(params, at, axis=0)
        rows = gen.forward_dynamics(np.delete(q, at, axis=0), qd if broadcast else
                                    np.delete(qd, at, axis=0), tau if broadcast else
                                    np.delete(tau, at, axis=0), params_ok)
        assert np.array_equal(rows[0 if k == 0 else 1], one)


@pytest.mark.parametrize("broadcast", [False, True])
@pytest.mark.parametrize("where", [1 / 2, 5 / 6])
def test_threads_singular(planar, broadcast, where):
    """One singular state in the middle or near the end of a batch shared among 2 or 3
    threads (whichever takes the piece holding it; threads=None: the cores)."""
    _, gen = planar
    count = 3 * MIN_CHUNK + 5
    at = int(count * where)
    params = _singular_params(gen, count, at)
    rng = np.random.default_rng(33)
    q = rng.uniform(-1, 1, (count, 2))
    qd, tau = (rng.uniform(-1, 1, 2) if broadcast else rng.uniform(-1, 1, (count, 2))
               for _ in range(2))
    for threads in (1, 2, 3, None):
        with pytest.raises(np.linalg.LinAlgError, match="forward_dynamics: M is singular"):
            gen.forward_dynamics(q, qd, tau, params, threads=threads)
    regular = np.delete(np.arange(count), at)
    args = (q[regular], qd if broadcast else qd[regular], tau if broadcast else tau[regular],
            params[regular])
    want = gen.forward_dynamics(*args, threads=1)
    for threads in (2, 3, None):
        assert np.array_equal(_fresh(gen.forward_dynamics, args, threads, want), want), threads


@pytest.mark.parametrize("bad, error", [
    (0, ValueError), (-1, ValueError), (-(2 ** 80), ValueError), (1.5, TypeError),
    (2.0, TypeError), ("2", TypeError), (True, TypeError), ([2], TypeError),
])
def test_threads_refused(puma, bad, error):
    robot, gen = puma
    q, _, _ = states(robot, count=3, seed=34)
    with pytest.raises(error) as info:
        gen.M(q, threads=bad)
    assert str(info.value) == f"M: threads must be a positive integer, got {bad!r}"


def test_threads_accepted(puma):
    robot, gen = puma
    q, qd, qdd = states(robot, count=5 * MIN_CHUNK, seed=35)
    want = gen.inverse_dynamics(q, qd, qdd, threads=1)
    for threads in (np.int64(2), 2 ** 80, 10 ** 6, None):   # huge: capped, not refused
        assert np.array_equal(gen.inverse_dynamics(q, qd, qdd, threads=threads), want)
    assert np.array_equal(gen.inverse_dynamics(qdd=qdd, threads=2, q=q, qd=qd), want)
    with pytest.raises(TypeError, match=r"takes 3 positional arguments but 4 were given"):
        gen.inverse_dynamics(q, qd, qdd, 2)              # keyword only
    with pytest.raises(TypeError, match="unexpected keyword argument 'thread'"):
        gen.inverse_dynamics(q, qd, qdd, thread=2)
    with pytest.raises(TypeError, match="missing 1 required positional argument: 'qdd'"):
        gen.inverse_dynamics(q, qd, threads=2)


@pytest.mark.parametrize("count", [0, 1, 10, 65, 2 * MIN_CHUNK - 1])
def test_threads_small_batches_unchanged(puma, count):
    """Batches too small to split: every threads= value is the single-thread loop, which
    is the single-state function's to rounding (in SIMD lanes from MIN_LANES states)."""
    robot, gen = puma
    for fn, args in _arguments(robot, gen, count, seed=36).items():
        f = getattr(gen, fn)
        want = f(*args, threads=1)
        for threads in (2, 7, None):
            assert _equal(_fresh(f, args, threads, want), want), (fn, count, threads)
        for i in sorted({0, count // 2, count - 1}) if count else ():
            one = f(*(a[i] for a in args))
            assert all(np.abs(w[i] - o).max() <= 1e-14 * np.abs(o).max()
                       for w, o in zip(_results(want), _results(one)))
    q = states(robot, count=1, seed=37)[0][0]
    assert gen.M(q, threads=3).shape == (6, 6)


def test_threads_from_python_threads(puma):
    """Python threads calling a threaded batch at once (the GIL released): each gets the
    same numbers."""
    robot, gen = puma
    args = _arguments(robot, gen, COUNT, seed=38)["forward_dynamics"]
    want = gen.forward_dynamics(*args, threads=1)
    with ThreadPoolExecutor(4) as pool:   # one holds the binding's pool, the others spawn
        got = list(pool.map(lambda t: gen.forward_dynamics(*args, threads=t),
                            [2, 3, None, 7] * 3))
    assert all(np.array_equal(g, want) for g in got)


# Run in a fresh interpreter (so that its threads are only the pool's, and forking is
# safe): the pool's workers are counted in /proc/self/task and their CPU time on their clocks.
_POOL_SCRIPT = """
import os, sys, threading, time
import numpy as np
sys.path.insert(0, {repo!r})
from eomgen import codegen
gen = codegen.load({folder!r}, backend="c")
args = list(np.load({args!r}))
f = gen.forward_dynamics
want = f(*args, threads=1)

def tasks():
    return sorted(int(t) for t in os.listdir("/proc/self/task"))

def cpu(tid):      # the thread's CPU time, ns (Linux's clock id of a thread)
    return time.clock_gettime_ns((~tid << 3) | 6)

base = tasks()
small = 2 * {min_chunk} - 1           # too few states to split: no worker
assert np.array_equal(f(*(a[:small] for a in args), threads=7), want[:small])
assert tasks() == base, "threads=7 on 2 MIN_CHUNK - 1 states starts no worker"
mid = 3 * {min_chunk} + 5             # one thread per MIN_CHUNK states: three
assert np.array_equal(f(*(a[:mid] for a in args), threads=7), want[:mid])
assert len(tasks()) == len(base) + 2, "threads=7 on 3 MIN_CHUNK + 5 states: two workers"
assert np.array_equal(f(*args, threads=2), want)
assert len(tasks()) == len(base) + 2, "threads=2 takes a kept worker"
assert np.array_equal(f(*args, threads=7), want)
workers = [t for t in tasks() if t not in base]
assert len(workers) == 6, f"threads=7 has six workers, not {{len(workers)}}"
for t in (2, 3, 7, 2, 3):
    assert np.array_equal(f(*args, threads=t), want)
assert len(tasks()) == len(base) + 6, "the workers are kept: no thread per call"

# the workers threads=2 does not use sleep: no spinning after calls that woke them
time.sleep(0.05)
before = {{t: cpu(t) for t in workers}}
for _ in range(40):
    assert np.array_equal(f(*args, threads=2), want)
    time.sleep(0.0005)
spent = sorted((cpu(t) - before[t]) / 1e6 for t in workers)
assert sum(spent[:-1]) < 10, f"unused workers took {{spent[:-1]}} ms"

# a forked child has no workers: it starts its own; forks while another thread calls
stop = threading.Event()
def busy():
    while not stop.is_set():
        assert np.array_equal(f(*args, threads=2), want)
caller = threading.Thread(target=busy)
caller.start()
children = []
for k in range(12):
    pid = os.fork()
    if pid == 0:
        alone = len(tasks())
        ok = np.array_equal(f(*args, threads=2), want)
        os._exit(0 if ok and alone == 1 and len(tasks()) == 2 else 1)
    children.append(pid)
    time.sleep(0.003)
stop.set()
caller.join()
deadline = time.monotonic() + 60
while children and time.monotonic() < deadline:
    for pid in list(children):
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            assert os.waitstatus_to_exitcode(status) == 0, "a forked child failed"
            children.remove(pid)
    time.sleep(0.01)
for pid in children:
    os.kill(pid, 9)
assert not children, "a forked child hung"
"""


@pytest.mark.skipif(not hasattr(os, "fork") or not os.path.isdir("/proc/self/task"),
                    reason="needs fork and Linux's /proc")
def test_pool(puma_folder, puma, tmp_path):
    """The binding's pool: one worker per extra thread (none for a batch too small to
    split, one thread per MIN_CHUNK states), kept for the next calls, the unused ones asleep; a forked child (also one forked while a call runs) starts its own;
    every result is the one-thread result."""
    robot, gen = puma
    args = _arguments(robot, gen, COUNT, seed=40)["forward_dynamics"]
    np.save(tmp_path / "args.npy", np.stack(args))
    code = _POOL_SCRIPT.format(repo=str(REPO), folder=str(puma_folder),
                               args=str(tmp_path / "args.npy"), min_chunk=MIN_CHUNK)
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]


@pytest.mark.parametrize("keyword", ["threads", "out"])
def test_keyword_names_cannot_collide(planar, tmp_path, keyword):
    """An argument named threads or out (a hand-edited manifest) would shadow the
    keyword: the binding refuses to build."""
    folder, _ = planar
    copy = tmp_path / folder.name
    shutil.copytree(folder, copy)
    manifest = json.loads((copy / "manifest.json").read_text())
    manifest["interface"]["functions"][0]["arguments"][0]["name"] = keyword
    (copy / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(BuildError, match="an argument named threads or out would collide"):
        codegen.load(copy, backend="c", cache=tmp_path / "cache")
