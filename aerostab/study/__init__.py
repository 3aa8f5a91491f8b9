"""Study layer: typed study files, cases and sweeps, study kinds, running them into results folders.

``load_study`` validates (every problem at once, as :class:`StudyError`), ``run_study`` runs
and writes ``results/<name>/``; ``KINDS`` holds the registered study kinds.
"""

from aerostab.lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(
    globals(),
    {
        "aerostab.study.errors": ("StudyError",),
        "aerostab.study.kinds": (
            "KINDS",
            "KindOutputs",
            "RunContext",
            "StudyKind",
            "register_kind",
        ),
        "aerostab.study.loader": (
            "ResolvedCase",
            "ResolvedStudy",
            "load_study",
        ),
        "aerostab.study.runner": (
            "StudyRun",
            "run_study",
            "validate_study",
        ),
    },
)
