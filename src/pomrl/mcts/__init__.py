"""UCT search on the simulator (:mod:`pomrl.mcts.uct`) and the TorchRL demonstrator module
(:class:`pomrl.mcts.demonstrator.UCTDemonstrator`, imported lazily so the search itself needs no torch)."""

from .uct import DEFAULT_C, DEFAULT_DEPTH, SearchOutput, SearchWorkspace, UCTSearch, uct_search

__all__ = [
    "DEFAULT_C",
    "DEFAULT_DEPTH",
    "SearchOutput",
    "SearchWorkspace",
    "UCTSearch",
    "UCTDemonstrator",
    "uct_search",
]


def __getattr__(name):
    if name == "UCTDemonstrator":
        from .demonstrator import UCTDemonstrator

        return UCTDemonstrator
    raise AttributeError(f"module 'pomrl.mcts' has no attribute {name!r}")
