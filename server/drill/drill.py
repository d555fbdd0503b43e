#!/usr/bin/env python3
"""Issue 12's drill of `hevlab serve`: a demanding user and an attacker on the same machine.

Loopback only, bounded in connections (at most --connections, default 200) and time (each
case a few seconds; the whole drill about two minutes). Standard library only.

    python3 server/drill/drill.py --bin target/release/hevlab [--json out.json]

Each case starts its own server on 127.0.0.1:0 with a fresh data directory and prints what it
measured. Run it against an old binary and a new one to get before/after figures.
"""

import argparse
import asyncio
import json
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time

HOST = "127.0.0.1"
CLK = os.sysconf("SC_CLK_TCK")


class Server:
    """A `hevlab serve` on a free loopback port, killed at the end."""

    def __init__(self, binary, extra=(), data_dir=None, web_dir=None):
        self.tmp = tempfile.mkdtemp(prefix="hevlab-drill-")
        self.data_dir = data_dir or os.path.join(self.tmp, "data")
        self.web_dir = web_dir or os.path.join(self.tmp, "no-web")
        args = [binary, "serve", "--addr", f"{HOST}:0", "--data-dir", self.data_dir,
                "--web-dir", self.web_dir, *extra]
        env = dict(os.environ, HEVLAB_LOG="warn")
        self.proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     env=env, text=True)
        line = self.proc.stdout.readline()
        if not line.startswith("hevlab listening on http://"):
            err = self.proc.stderr.read()
            raise RuntimeError(f"server did not start: {line!r} {err!r}")
        hostport = line.strip().removeprefix("hevlab listening on http://").rstrip("/")
        self.port = int(hostport.rsplit(":", 1)[1])
        self.pid = self.proc.pid

    def stop(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()

    def cleanup(self):
        self.stop()
        shutil.rmtree(self.tmp, ignore_errors=True)

    def proc_status(self):
        """Threads and resident memory (MB) from /proc."""
        out = {}
        try:
            with open(f"/proc/{self.pid}/status") as f:
                for line in f:
                    if line.startswith("Threads:"):
                        out["threads"] = int(line.split()[1])
                    elif line.startswith("VmRSS:"):
                        out["rss_mb"] = int(line.split()[1]) / 1024
        except FileNotFoundError:
            pass
        return out

    def cpu_s(self):
        try:
            with open(f"/proc/{self.pid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
            return (int(fields[11]) + int(fields[12])) / CLK
        except FileNotFoundError:
            return 0.0


async def request(port, method, path, body=None, headers=None, timeout=30.0):
    """One request on a new connection; (status, headers dict, body bytes, seconds)."""
    start = time.monotonic()
    data = b"" if body is None else (body if isinstance(body, bytes) else json.dumps(body).encode())
    head = [f"{method} {path} HTTP/1.1", f"Host: {HOST}", "Connection: close"]
    if body is not None:
        head += ["Content-Type: application/json", f"Content-Length: {len(data)}"]
    for k, v in (headers or {}).items():
        head.append(f"{k}: {v}")
    try:
        reader, writer = await asyncio.wait_for(asyncio.open_connection(HOST, port), timeout)
        writer.write(("\r\n".join(head) + "\r\n\r\n").encode() + data)
        await writer.drain()
        raw = await asyncio.wait_for(reader.read(-1), timeout)
        writer.close()
    except (asyncio.TimeoutError, OSError) as e:
        return (0, {}, str(e).encode(), time.monotonic() - start)
    elapsed = time.monotonic() - start
    head_text, _, rest = raw.partition(b"\r\n\r\n")
    lines = head_text.decode(errors="replace").split("\r\n")
    try:
        status = int(lines[0].split(" ")[1])
    except (IndexError, ValueError):
        return (0, {}, raw, elapsed)
    hdrs = {}
    for line in lines[1:]:
        k, _, v = line.partition(":")
        hdrs[k.strip().lower()] = v.strip()
    if hdrs.get("transfer-encoding") == "chunked":
        body_out, buf = b"", rest
        while buf:
            size_line, _, buf = buf.partition(b"\r\n")
            size = int(size_line or b"0", 16)
            if size == 0:
                break
            body_out += buf[:size]
            buf = buf[size + 2:]
        rest = body_out
    return (status, hdrs, rest, elapsed)


def pct(values, q):
    if not values:
        return None
    values = sorted(values)
    return values[min(len(values) - 1, int(q * len(values)))]


async def health_probe(port, stop, samples):
    while not stop.is_set():
        status, _, _, t = await request(port, "GET", "/api/health", timeout=10)
        samples.append(t if status == 200 else 10.0)
        await asyncio.sleep(0.1)


# ---- case 1 -------------------------------------------------------------------------------

async def case_flood(binary, connections, seconds):
    """Case 1: `connections` clients posting a dynamic WLTC run with its trace for `seconds`."""
    srv = Server(binary)
    body = {"arch": "two-mode-evt", "cycle": "wltc3b", "method": "dynamic", "trace": True}
    deadline = time.monotonic() + seconds
    counts = {}
    peak = {"threads": 0, "rss_mb": 0.0}
    stop_probe = asyncio.Event()
    health = []

    async def client():
        while time.monotonic() < deadline:
            status, _, _, _ = await request(srv.port, "POST", "/api/simulate", body, timeout=60)
            counts[status] = counts.get(status, 0) + 1

    async def sampler():
        while not stop_probe.is_set():
            s = srv.proc_status()
            peak["threads"] = max(peak["threads"], s.get("threads", 0))
            peak["rss_mb"] = max(peak["rss_mb"], s.get("rss_mb", 0.0))
            await asyncio.sleep(0.25)

    probe = asyncio.create_task(health_probe(srv.port, stop_probe, health))
    samp = asyncio.create_task(sampler())
    clients = [asyncio.create_task(client()) for _ in range(connections)]
    await asyncio.sleep(max(0.0, deadline - time.monotonic()))
    # The clients leave: every connection closed at once.
    for c in clients:
        c.cancel()
    await asyncio.gather(*clients, return_exceptions=True)
    left_at = time.monotonic()
    stop_probe.set()
    await probe
    await samp
    # How long the server keeps computing for clients that are gone.
    last_cpu, busy_until = srv.cpu_s(), left_at
    while time.monotonic() - left_at < 60:
        await asyncio.sleep(0.5)
        cpu = srv.cpu_s()
        if cpu - last_cpu > 0.1:
            busy_until = time.monotonic()
        elif time.monotonic() - busy_until > 2:
            break
        last_cpu = cpu
    after = srv.proc_status()
    srv.cleanup()
    return {
        "connections": connections,
        "seconds": seconds,
        "answers_by_status": {str(k): v for k, v in sorted(counts.items())},
        "peak_threads": peak["threads"],
        "peak_rss_mb": round(peak["rss_mb"], 1),
        "rss_after_mb": round(after.get("rss_mb", 0.0), 1),
        "health_p50_s": round(pct(health, 0.5) or 0, 3),
        "health_p99_s": round(pct(health, 0.99) or 0, 3),
        "work_after_clients_left_s": round(busy_until - left_at, 1),
    }


# ---- case 2 -------------------------------------------------------------------------------

async def case_idle(binary, connections):
    """Case 2: `connections` idle connections and one sending a header byte a second."""
    srv = Server(binary)
    idle = []
    for _ in range(connections):
        try:
            idle.append(await asyncio.open_connection(HOST, srv.port))
        except OSError:
            break
    await asyncio.sleep(0.5)
    status, _, _, t = await request(srv.port, "GET", "/api/health", timeout=5)
    health = {"status": status, "seconds": round(t, 3)}

    # A client sending its headers one byte a second, for at most 20 s.
    reader, writer = await asyncio.open_connection(HOST, srv.port)
    slow_closed_after = None
    start = time.monotonic()
    for b in f"GET /api/health HTTP/1.1\r\nHost: {HOST}\r\nX-Pad: {'a' * 40}\r\n".encode():
        if time.monotonic() - start > 20:
            break
        try:
            writer.write(bytes([b]))
            await writer.drain()
            data = await asyncio.wait_for(reader.read(1024), 1.0)
            if data == b"" or data.startswith(b"HTTP/1.1 408"):
                slow_closed_after = round(time.monotonic() - start, 1)
                break
        except asyncio.TimeoutError:
            continue
        except OSError:
            slow_closed_after = round(time.monotonic() - start, 1)
            break

    # How many of the idle connections the server closed by now.
    closed = 0
    for r, w in idle:
        try:
            data = await asyncio.wait_for(r.read(1), 0.01)
            if data == b"":
                closed += 1
        except asyncio.TimeoutError:
            pass
        except OSError:
            closed += 1
        w.close()
    waited = round(time.monotonic() - start + 0.5, 1)
    srv.cleanup()
    return {
        "idle_connections": len(idle),
        "health_with_them_open": health,
        "slow_header_client_closed_after_s": slow_closed_after,
        "idle_closed_by_server": f"{closed} of {len(idle)} after {waited} s",
    }


# ---- case 3 -------------------------------------------------------------------------------

def dir_bytes(path):
    total = 0
    for root, _, files in os.walk(path):
        for f in files:
            try:
                total += os.path.getsize(os.path.join(root, f))
            except OSError:
                pass
    return total


async def case_disk(binary, cycles):
    """Case 3: submit-and-cancel in a loop with a 100 KB vehicle name."""
    srv = Server(binary)
    job = {"arch": "b-isg", "grid": [2, 2], "method": "grid",
           "pareto": {"population": 4, "generations": 1, "seed": 1},
           "vehicle": {"name": "x" * 100_000}}
    statuses = {}
    start = time.monotonic()
    for _ in range(cycles):
        status, _, body, _ = await request(srv.port, "POST", "/optimize", job)
        statuses[status] = statuses.get(status, 0) + 1
        if status == 202:
            jid = json.loads(body)["id"]
            await request(srv.port, "DELETE", f"/optimize/{jid}")
    took = time.monotonic() - start
    _, _, hbody, _ = await request(srv.port, "GET", "/api/health")
    health = json.loads(hbody) if hbody else {}
    # DELETE of a finished job.
    short = dict(job, vehicle={"name": "drill"})
    status, _, body, _ = await request(srv.port, "POST", "/optimize", short)
    delete_finished = None
    if status == 202:
        jid = json.loads(body)["id"]
        await request(srv.port, "DELETE", f"/optimize/{jid}")
        for _ in range(200):
            _, _, b, _ = await request(srv.port, "GET", f"/optimize/{jid}")
            if json.loads(b).get("status") in ("done", "failed", "cancelled"):
                break
            await asyncio.sleep(0.05)
        delete_finished, _, _, _ = await request(srv.port, "DELETE", f"/optimize/{jid}")
    out = {
        "cycles": cycles,
        "submit_status": {str(k): v for k, v in sorted(statuses.items())},
        "seconds": round(took, 2),
        "stored_mb": round(dir_bytes(srv.data_dir) / 1e6, 2),
        "health_disk_bytes": health.get("disk_bytes"),
        "delete_of_a_finished_job": delete_finished,
    }
    srv.cleanup()
    return out


# ---- case 4 -------------------------------------------------------------------------------

async def case_cost(binary):
    """Case 4: the 3 825-dynamic-evaluation job; then one client filling the queue."""
    srv = Server(binary, ["--workers", "1"])
    huge = {"arch": "two-mode-evt", "grid": [40, 40], "sim_method": "dynamic",
            "refine_iterations": 100, "pareto": {"population": 64, "generations": 30, "seed": 1}}
    status, _, body, _ = await request(srv.port, "POST", "/optimize", huge)
    first = {"status": status, "kind": json.loads(body).get("error", {}).get("kind") if body else None}
    if status == 202:
        await request(srv.port, "DELETE", f"/optimize/{json.loads(body)['id']}")
    # One client submits default jobs until refused.
    accepted, refusal = 0, None
    for _ in range(40):
        status, hdrs, body, _ = await request(srv.port, "POST", "/optimize", {"arch": "b-isg"})
        if status == 202:
            accepted += 1
            continue
        refusal = {"status": status, "retry_after_s": hdrs.get("retry-after"),
                   "kind": json.loads(body).get("error", {}).get("kind")}
        break
    srv.cleanup()
    return {"huge_job": first, "one_client_jobs_accepted": accepted, "then": refusal}


# ---- case 5 -------------------------------------------------------------------------------

async def case_static(binary):
    """Case 5: a 256-byte file name and 3 000 segments under the web bundle."""
    tmp = tempfile.mkdtemp(prefix="hevlab-drill-web-")
    with open(os.path.join(tmp, "index.html"), "w") as f:
        f.write("<!doctype html><title>drill</title>")
    srv = Server(binary, web_dir=tmp)
    out = {}
    for name, path in [("name_256_bytes", "/" + "a" * 256), ("segments_3000", "/a" * 3000)]:
        status, _, body, _ = await request(srv.port, "GET", path)
        out[name] = {"status": status, "body_bytes": len(body)}
    srv.cleanup()
    shutil.rmtree(tmp, ignore_errors=True)
    return out


# ---- case 6 -------------------------------------------------------------------------------

async def case_stop(binary, sig):
    """Case 6: a stop signal while a job runs and an SSE client follows it."""
    srv = Server(binary, ["--workers", "1", "--eval-threads", "1"])
    # A 30 x 30 grid: about a thousand evaluations, tens of seconds on one thread.
    status, _, body, _ = await request(srv.port, "POST", "/optimize",
                                       {"arch": "b-isg", "grid": [30, 30]})
    jid = json.loads(body)["id"]
    for _ in range(200):
        _, _, b, _ = await request(srv.port, "GET", f"/optimize/{jid}")
        if json.loads(b).get("status") == "running":
            break
        await asyncio.sleep(0.05)
    reader, writer = await asyncio.open_connection(HOST, srv.port)
    writer.write(f"GET /optimize/{jid}/events HTTP/1.1\r\nHost: {HOST}\r\n\r\n".encode())
    await writer.drain()
    await reader.read(256)
    start = time.monotonic()
    os.kill(srv.pid, sig)
    sse_closed = None

    async def sse():
        nonlocal sse_closed
        while True:
            data = await reader.read(4096)
            if not data:
                sse_closed = round(time.monotonic() - start, 2)
                return

    try:
        await asyncio.wait_for(sse(), 30)
    except (asyncio.TimeoutError, OSError):
        pass
    exited = None
    while time.monotonic() - start < 30:
        if srv.proc.poll() is not None:
            exited = round(time.monotonic() - start, 2)
            break
        await asyncio.sleep(0.05)
    code = srv.proc.poll()
    srv.stop()
    # Restart on the same data and read the job's attempts.
    again = Server(binary, ["--workers", "1", "--eval-threads", "1"], data_dir=srv.data_dir)
    _, _, b, _ = await request(again.port, "GET", f"/optimize/{jid}")
    job = json.loads(b)
    again.cleanup()
    srv.cleanup()
    return {"signal": signal.Signals(sig).name, "sse_closed_after_s": sse_closed,
            "exited_after_s": exited, "exit_code": code,
            "after_restart": {"status": job.get("status"), "attempts": job.get("attempts")}}


# ---- cases 7 and 9 ------------------------------------------------------------------------

async def case_hostile(binary):
    """Case 7 (foreign Host) and case 9 (0-byte store, 500 KB arch, max -1)."""
    srv = Server(binary)
    out = {}
    status, _, _, _ = await request(srv.port, "GET", "/api/health",
                                    headers={"Host": "rebound.example"})
    # The request above sent two Host headers (ours, then the foreign one); send only it.
    reader, writer = await asyncio.open_connection(HOST, srv.port)
    writer.write(b"GET /optimize HTTP/1.1\r\nHost: rebound.example\r\nConnection: close\r\n\r\n")
    raw = await reader.read(-1)
    out["foreign_host_status"] = int(raw.split(b" ")[1]) if raw else 0
    status, _, body, _ = await request(srv.port, "POST", "/api/simulate",
                                       {"arch": "q" * 500_000, "cycle": "ftp75"})
    out["arch_500kb"] = {"status": status, "error_bytes": len(body)}
    status, _, body, _ = await request(srv.port, "POST", "/optimize",
                                       {"arch": "b-isg", "grid": [2, 2], "method": "grid",
                                        "constraints": {"t_0_96_kph_s": {"max": -1}}})
    out["max_minus_1"] = status
    if status == 202:
        await request(srv.port, "DELETE", f"/optimize/{json.loads(body)['id']}")
    # 6 concurrent first calls to /api/compare: total time (one computation, or six).
    start = time.monotonic()
    results = await asyncio.gather(*[request(srv.port, "GET", "/api/compare", timeout=120)
                                     for _ in range(6)])
    out["compare_6_concurrent_first_calls"] = {
        "statuses": sorted({r[0] for r in results}),
        "seconds": round(time.monotonic() - start, 2),
        "server_cpu_s": round(srv.cpu_s(), 2),
    }
    status, _, body, _ = await request(srv.port, "GET", "/metrics")
    out["metrics_status"] = status
    srv.cleanup()
    empty = tempfile.mkdtemp(prefix="hevlab-drill-empty-")
    open(os.path.join(empty, "jobs.sqlite3"), "w").close()
    try:
        s = Server(binary, data_dir=empty)
        out["zero_byte_store"] = "started"
        s.cleanup()
    except RuntimeError as e:
        out["zero_byte_store"] = "refused: " + str(e)[:160]
    shutil.rmtree(empty, ignore_errors=True)
    return out


async def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bin", required=True, help="the hevlab binary")
    ap.add_argument("--connections", type=int, default=200, help="flood connections (<= 300)")
    ap.add_argument("--seconds", type=float, default=10.0, help="flood duration (<= 30)")
    ap.add_argument("--idle", type=int, default=300, help="idle connections (<= 300)")
    ap.add_argument("--only", default="", help="comma-separated cases to run (flood,idle,disk,cost,static,stop,hostile)")
    ap.add_argument("--json", help="also write the figures to this file")
    a = ap.parse_args()
    connections = min(a.connections, 300)
    seconds = min(a.seconds, 30.0)
    idle = min(a.idle, 300)
    cases = {
        "flood": lambda: case_flood(a.bin, connections, seconds),
        "idle": lambda: case_idle(a.bin, idle),
        "disk": lambda: case_disk(a.bin, 200),
        "cost": lambda: case_cost(a.bin),
        "static": lambda: case_static(a.bin),
        "stop_sigterm": lambda: case_stop(a.bin, signal.SIGTERM),
        "stop_sigint": lambda: case_stop(a.bin, signal.SIGINT),
        "hostile": lambda: case_hostile(a.bin),
    }
    only = [c for c in a.only.split(",") if c]
    figures = {}
    for name, run in cases.items():
        if only and not any(name.startswith(o) for o in only):
            continue
        t = time.monotonic()
        try:
            figures[name] = await run()
        except Exception as e:  # a case that breaks the old server is a figure too
            figures[name] = {"error": repr(e)[:300]}
        print(f"{name} ({time.monotonic() - t:.1f} s): {json.dumps(figures[name])}", flush=True)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(figures, f, indent=2)


if __name__ == "__main__":
    asyncio.run(main())
