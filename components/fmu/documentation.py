"""``documentation/index.html`` of each FMU, written from the one variable table.

What the FMU computes and its equations come from the docstring of the
core module; the variables and parameters (with causality, defaults,
dependencies and descriptions) come from its :class:`Interface`. Build
time only; standard library only.
"""

from __future__ import annotations

import html
import inspect
from pathlib import Path

from ..runtime.interface import Interface

__all__ = ["write_documentation"]

_HOST_NOTE = """
<h2>Running this FMU</h2>
<p>The FMU runs Python code: it needs CPython {python} with numpy and
pythonfmu (<code>needsExecutionTool</code> is true for that reason). On Linux
the FMU's binary is a small loader without Python symbols. In a Python host
(FMPy, libcosimpy, ecospy) the host's own Python runs the FMU; it must be
{python}. In any other host the loader loads the Python recorded at build
time in <code>resources/python.cfg</code> (its libpython, home and module
search path) by itself: no <code>LD_PRELOAD</code>, no
<code>PYTHONHOME</code>/<code>PYTHONPATH</code>. To use another Python,
write its config with
<code>python{python} resources/write_python_cfg.py &gt; python.cfg</code>
and set <code>IDOBFUZZY_PYTHON=/path/to/python.cfg</code>. If that Python is
missing or lacks numpy, <code>fmi2Instantiate</code> returns NULL with a log
message saying what is missing. The host may unload and reload the binary
between instances and run several instances of one file at once.
Errors (non-finite inputs, invalid parameters, calls out of order, a
communication point other than the FMU's time) return <code>fmi2Error</code>
with a log message naming the culprit; the FMU stays usable.</p>
"""


def _rows(header, rows) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row)
                   + "</tr>" for row in rows)
    return f"<table border='1' cellpadding='3'><tr>{head}</tr>{body}</table>"


def write_documentation(folder: Path, model_name: str, interface: Interface,
                        core_module, python_version: str) -> Path:
    """Write ``folder/index.html`` for one FMU and return its path.

    Parameters
    ----------
    folder : Path
        Created if missing.
    model_name : str
        The FMU's model name.
    interface : Interface
        Its variable table.
    core_module : module
        The core module whose docstring states the equations.
    python_version : str
        ``"3.11"``: the Python the FMU was built for.
    """
    folder.mkdir(parents=True, exist_ok=True)
    equations = inspect.getdoc(core_module) or ""
    inputs = _rows(("input", "description"),
                   [(p.name, p.description) for p in interface.inputs])
    outputs = _rows(("output", "depends on (same instant)", "description"),
                    [(p.name, " ".join(p.depends_on) or "-", p.description)
                     for p in interface.outputs])
    parameters = _rows(("parameter", "type", "default", "variability", "description"),
                       [(p.name, {float: "Real", int: "Integer", bool: "Boolean"}[p.kind],
                         p.default, "tunable" if p.tunable else "fixed", p.description)
                        for p in interface.parameters])
    page = f"""<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>{html.escape(model_name)}</title></head>
<body>
<h1>{html.escape(model_name)}</h1>
<p>{html.escape(interface.description)}. FMI 2.0 co-simulation, built with pythonfmu.</p>
<h2>What it computes</h2>
<pre>{html.escape(equations)}</pre>
<h2>Time semantics</h2>
<p>Communication points are t_k = t_start + k H. Inputs are held constant over
[t_k, t_k+1) (zero-order hold) and continuous parts are solved exactly for
such inputs. An output that depends on an input at the same instant already
reflects a new input after fmi2SetReal. Discrete blocks sample at the first
communication point at or after each sample instant t_start + j Ts.</p>
<h2>Inputs</h2>{inputs}
<h2>Outputs</h2>{outputs}
<h2>Parameters</h2>{parameters}
{_HOST_NOTE.format(python=html.escape(python_version))}
</body></html>
"""
    path = folder / "index.html"
    path.write_text(page, encoding="utf-8")
    return path
