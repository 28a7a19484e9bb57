"""``parkplan serve``: the planner page and its JSON API on a local web server.

Starlette on uvicorn: a small, well-kept ASGI stack whose event loop holds hundreds of waiting
requests cheaply while plans run elsewhere. Plans run in a pool of worker processes (one per
core by default), not threads: the planner holds the GIL in its Python parts, so threads would
plan one at a time; each worker loads the kernels once when it starts. The standard library's
``http.server`` would have needed a thread per waiting request and hand-written body limits.

Routes: ``GET /`` the planner page (:mod:`parkplan.viz.pages`), ``GET /lots`` and
``GET /lots/NAME`` the built-in lots as scenario files, ``POST /plan`` (:mod:`parkplan.web.api`),
``GET /health``. Every error is JSON ``{"error": "field: problem"}``: 400 for bad input, 413 for
a body over ``max_body_bytes``, 503 when ``max_pending`` requests are already waiting or a worker
died, 504 when a plan did not come back within ``request_timeout_s``; never a traceback.
"""

from __future__ import annotations

import asyncio
import os
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from contextlib import asynccontextmanager
from dataclasses import dataclass

from parkplan.checks import in_range, integer, setting, validate
from parkplan.web.api import handle_text
from parkplan.world.scenario import Scenario


def _cores() -> int:
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)


@dataclass(frozen=True)
class ServeSettings:
    """How the server runs.

    Attributes
    ----------
    host, port : str, int
        Where it listens; ``127.0.0.1`` (this machine only) unless told otherwise.
    workers : int
        Planner processes.
    max_body_bytes : int
        Largest request body accepted.
    max_time_limit_s : float
        Largest time budget a request may ask for (the default budget is 2 s).
    request_timeout_s : float
        How long a request waits for its plan, queueing included, before a 504.
    max_pending : int
        Requests planned or waiting at once; more are refused with 503.
    """

    host: str = "127.0.0.1"
    port: int = setting(8000, integer(0, 65535))
    workers: int = setting(rule=integer(1, 256), factory=_cores)
    max_body_bytes: int = setting(2_000_000, integer(1_000))
    max_time_limit_s: float = setting(10.0, in_range(0.0, 600.0, open_low=True))
    request_timeout_s: float = setting(60.0, in_range(0.0, 3600.0, open_low=True))
    max_pending: int = setting(1000, integer(1))

    def __post_init__(self) -> None:
        validate(self)


def _warm() -> None:
    from parkplan.planning.planner import warm_up

    warm_up()


def _start_worker(server_pid: int) -> None:
    """A planner process's start: it leaves when the server does, however the server ended (a
    SIGKILL to the server alone left its workers waiting forever), and a SIGTERM of its own ends
    it; then it warms up."""
    import signal
    import threading
    import time

    # forked from uvicorn, the process would keep its handlers, which swallow SIGTERM here
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the server's to handle

    def watch() -> None:
        while os.getppid() == server_pid:
            time.sleep(0.5)
        os._exit(0)

    threading.Thread(target=watch, name="parkplan-server-watch", daemon=True).start()
    _warm()


class _Planners:
    """The worker pool, rebuilt if a worker dies (a plan that crashed its process)."""

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self.pool: ProcessPoolExecutor | None = None
        self.pending = 0

    def start(self) -> None:
        self.pool = self._pool()
        for f in [self.pool.submit(_warm) for _ in range(self.workers)]:
            f.result()

    def _pool(self) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(self.workers, initializer=_start_worker, initargs=(os.getpid(),))

    def stop(self) -> None:
        if self.pool is not None:
            self.pool.shutdown(wait=False, cancel_futures=True)

    async def run(self, body: bytes, s: ServeSettings) -> tuple[int, str | dict]:
        """(status, the answer's JSON text, or an error object)."""
        loop = asyncio.get_running_loop()
        pool = self.pool
        try:
            future = loop.run_in_executor(pool, handle_text, body, s.max_time_limit_s)
            return await asyncio.wait_for(future, s.request_timeout_s)
        except asyncio.TimeoutError:
            return 504, {"error": f"plan: no answer within {s.request_timeout_s:g} s"}
        except BrokenProcessPool:
            if self.pool is pool:  # the first request to see it rebuilds the pool
                self.pool = self._pool()
            return 503, {"error": "plan: the planner process stopped while planning this request; try again"}


def create_app(scenario: Scenario, settings: ServeSettings | None = None):
    """The Starlette app serving ``scenario`` first."""
    from starlette.applications import Starlette
    from starlette.requests import ClientDisconnect, Request
    from starlette.responses import HTMLResponse, JSONResponse, Response
    from starlette.routing import Route

    from parkplan.viz.pages import planner_html
    from parkplan.world.jsonio import dumps
    from parkplan.world.lots import BUILTIN_LOTS

    s = settings or ServeSettings()
    planners = _Planners(s.workers)

    def answer(status: int, body: dict | str) -> Response:
        text = body if isinstance(body, str) else dumps(body)
        return Response(text, status_code=status, media_type="application/json")

    async def page(request: Request) -> Response:
        return HTMLResponse(planner_html(scenario.to_dict(), list(BUILTIN_LOTS)))

    async def lots(request: Request) -> Response:
        return JSONResponse({"lots": list(BUILTIN_LOTS)})

    async def lot(request: Request) -> Response:
        name = request.path_params["name"]
        if name not in BUILTIN_LOTS:
            return answer(404, {"error": f"lot: no built-in lot {name!r} (one of {', '.join(BUILTIN_LOTS)})"})
        return answer(200, BUILTIN_LOTS[name]().to_dict())

    async def health(request: Request) -> Response:
        return JSONResponse({"ok": True, "workers": s.workers, "pending": planners.pending})

    async def plan(request: Request) -> Response:
        declared = request.headers.get("content-length")
        if declared is not None and (not declared.isdigit() or int(declared) > s.max_body_bytes):
            return answer(413, {"error": f"body: larger than {s.max_body_bytes} bytes"})
        if planners.pending >= s.max_pending:
            return answer(503, {"error": f"server: {s.max_pending} requests already waiting; try again"})
        planners.pending += 1
        try:
            body = bytearray()
            async for chunk in request.stream():  # a body without a length is limited as it arrives
                body += chunk
                if len(body) > s.max_body_bytes:
                    return answer(413, {"error": f"body: larger than {s.max_body_bytes} bytes"})
            return answer(*await planners.run(bytes(body), s))
        except ClientDisconnect:
            return Response(status_code=499)
        finally:
            planners.pending -= 1

    @asynccontextmanager
    async def lifespan(app):
        await asyncio.get_running_loop().run_in_executor(None, planners.start)
        try:
            yield
        finally:
            planners.stop()

    routes = [Route("/", page), Route("/lots", lots), Route("/lots/{name}", lot), Route("/health", health),
              Route("/plan", plan, methods=["POST"])]  # fmt: skip
    return Starlette(
        routes=routes,
        lifespan=lifespan,
        exception_handlers={
            404: lambda request, exc: answer(404, {"error": f"path: no such page {request.url.path}"}),
            405: lambda request, exc: answer(405, {"error": f"method: {request.method} not allowed here"}),
            500: lambda request, exc: answer(500, {"error": f"server: {type(exc).__name__}: {exc}"}),
        },
    )


def serve(scenario: Scenario, settings: ServeSettings | None = None) -> None:
    """Run the server until interrupted."""
    import uvicorn

    s = settings or ServeSettings()
    uvicorn.run(create_app(scenario, s), host=s.host, port=s.port, log_level="warning")
