"""The lab dashboard: a web page that watches and drives the rig (``coilbot lab``).

- :mod:`coilbot.lab.rig`: the board, camera and tracker, simulated or real;
- :mod:`coilbot.lab.session`: :class:`LabSession`, the loop thread and the operator's requests;
- :mod:`coilbot.lab.server`: the FastAPI/uvicorn server, token gate and WebSocket hub;
- ``static/``: the page (vanilla JS and canvas);
- :mod:`coilbot.lab.browser`: Debian's chromium through Playwright, and :func:`screenshot`.

The layering is one way: ``lab`` uses ``control`` and ``hardware``, never the reverse.
"""

from coilbot.lab.browser import screenshot

__all__ = ["screenshot"]
