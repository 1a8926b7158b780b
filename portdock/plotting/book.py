"""What every chapter does before its first figure, in one call: :func:`setup_chapter`.

A chapter imports what it reads (its imports stay on the page) and then calls
``plotting.setup_chapter()`` once, instead of repeating the same few lines of plumbing.

Introduced in chapter 0, *Preface*.
"""

from __future__ import annotations

import sys

from ..exact.evaluation import NEAR_OPTIMAL_SCORE, NEAR_OPTIMAL_SUCCESS
from .style import use_book_style

__all__ = ["THRESHOLD_GLUE", "setup_chapter"]


def _threshold_texts() -> dict[str, str]:
    return {"near_score": f"{NEAR_OPTIMAL_SCORE:g}", "near_success": f"{NEAR_OPTIMAL_SUCCESS:g}"}


#: the glue names of the near-optimal rule (chapter 2) and the text each is glued as:
#: ``{glue:text}`near_score``` and ``{glue:text}`near_success``` in any chapter's prose
THRESHOLD_GLUE = _threshold_texts()


def setup_chapter(*, torch_threads: int = 1, glue_thresholds: bool = True) -> dict[str, str]:
    """Set a chapter up: torch's threads, the book's figure style, the near-optimal rule's glue.

    - **torch**: if the chapter imported torch, it runs on ``torch_threads`` threads (the
      networks are tiny: a second thread only waits for the first). torch is never
      imported here, so a chapter without it (chapter 2's tabular learner) stays without it;
      numpy's threads are set when :mod:`portdock` is imported (:mod:`portdock.threads`).
    - **style**: :func:`~portdock.plotting.style.use_book_style`, figures at the column's
      width with fonts of at least 10 pt.
    - **glue**: where ``glue_thresholds`` is true and myst-nb is installed, the thresholds of
      the near-optimal rule are glued as ``near_score`` and ``near_success``
      (:data:`THRESHOLD_GLUE`), so that prose quotes them instead of typing them.

    Returns the glued texts by name (empty where nothing was glued).
    """
    if isinstance(torch_threads, bool) or not isinstance(torch_threads, int) or torch_threads < 1:
        raise ValueError(f"torch_threads must be a positive whole number, got {torch_threads!r}")
    torch = sys.modules.get("torch")
    if torch is not None and hasattr(torch, "set_num_threads"):
        torch.set_num_threads(torch_threads)
    use_book_style()
    if not glue_thresholds:
        return {}
    try:
        from myst_nb import glue
    except ImportError:  # reading the package without the book's tools: nothing to glue into
        return {}
    texts = _threshold_texts()
    for name, text in texts.items():
        glue(name, text, display=False)
    return texts
