"""The Voilà test server's kernel manager: at most ``max_kernels`` kernels at a time.

Voilà starts one kernel per page it renders. The tests close every page they open (which
shuts its kernel down), but a page that fails half-way could leave its kernel behind, and
on a two-core machine a pile of kernels executing notebooks slows every later test. This
manager makes a new page wait (up to ``wait_s``) until fewer than ``max_kernels`` kernels
run; then it refuses with an HTTP 503 that names the limit. The browser tests start Voilà
with ``--VoilaConfiguration.multi_kernel_manager_class=voila_kernels.BoundedKernelManager``
(this folder on ``PYTHONPATH``).

With ``FL_VOILA_PROFILE`` set (a log file), each kernel starts with the profile of
``voila_profile`` installed: it logs every cell's and widget message's CPU and wall time.
"""

from __future__ import annotations

import asyncio
import os
import time

from jupyter_server.services.kernels.kernelmanager import AsyncMappingKernelManager
from tornado import web
from traitlets import Float, Integer


class BoundedKernelManager(AsyncMappingKernelManager):
    """An ``AsyncMappingKernelManager`` that runs at most ``max_kernels`` kernels."""

    max_kernels = Integer(2, config=True, help="kernels that may run at the same time")
    wait_s = Float(600.0, config=True, help="how long a new kernel waits for a free place")

    async def start_kernel(self, *args, **kwargs):
        deadline = time.monotonic() + self.wait_s
        while len(self.list_kernel_ids()) >= self.max_kernels:
            if time.monotonic() > deadline:
                raise web.HTTPError(503, f"{len(self.list_kernel_ids())} kernels running, "
                                         f"the test server allows {self.max_kernels}; none "
                                         f"ended within {self.wait_s:g} s")
            await asyncio.sleep(0.1)
        log = os.environ.get("FL_VOILA_PROFILE")
        if log:
            import voila_profile

            env = dict(kwargs.get("env") or os.environ)
            env["IPYTHONDIR"] = str(voila_profile.startup_dir(log))
            kwargs["env"] = env
        return await super().start_kernel(*args, **kwargs)
