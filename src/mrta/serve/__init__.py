"""``mrta serve``: an HTTP planning service and a live web page of the fleet.

The service is a thin layer over the library: requests are parsed here, and
everything they contain is validated by the same functions the CLI uses
(:func:`mrta.problem_from_dict`, the solver registry, ...), so both reject the
same inputs with the same words. It needs the ``serve`` extra
(``pip install "mrta[serve]"``: FastAPI and uvicorn); this package itself
imports neither until :func:`mrta.serve.app.create_app` is called.
"""

from mrta.serve.config import ServeConfig
from mrta.serve.errors import RequestError

__all__ = ["RequestError", "ServeConfig"]
