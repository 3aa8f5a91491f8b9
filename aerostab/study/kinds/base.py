"""What a study kind is: its extra sections, its checks, and ``run(resolved_cases, context)``.

A kind is registered by name in :data:`aerostab.study.kinds.KINDS`. The study layer
validates a file against :meth:`StudyKind.study_model` (the common sections plus the kind's
own), expands the cases, and calls :meth:`StudyKind.run` with the resolved cases; the
runner writes the returned tables and arrays into the (temporary) results folder, then
calls :meth:`StudyKind.plot`, which makes figures from those saved files only.
"""

import copy
import dataclasses
import functools
from pathlib import Path
from typing import Any

from pydantic import create_model

from aerostab.study.limits import SizeEstimate
from aerostab.study.schema import COMMON_SECTIONS, Section, StudyBase, StudyHeader, option


@dataclasses.dataclass
class RunContext:
    """What a kind's ``run`` gets besides the cases.

    Attributes:
        out_dir: the temporary results folder being written (renamed when complete).
        final_dir: where the folder will be once complete.
        checkpoint_dir: a folder that survives an interrupted run (for ``--resume``); the
            runner deletes it after a successful run. Kinds that checkpoint create it.
        resume: continue from ``checkpoint_dir`` instead of starting afresh.
        progress: show progress bars (tqdm on stderr; ``None``: only on a terminal).
        executor: where the Monte Carlo chunks run (``--cluster``: an
            :class:`~aerostab.montecarlo.ensemble.ChunkExecutor`); ``None``: in this process.
    """

    out_dir: Path
    final_dir: Path
    checkpoint_dir: Path
    resume: bool = False
    progress: bool | None = None
    executor: Any = None


@dataclasses.dataclass
class KindOutputs:
    """What ``run`` returns.

    Attributes:
        summary: headline numbers for summary.json (the kind's keys; JSON-able).
        tables: file name → {column: 1-D array}, written as CSV in column order.
        arrays: name → numpy array, returned by :func:`aerostab.run_study` as ``.arrays``.
        npz: file name → {name: array or :class:`~aerostab.results.StreamedArray`}, written by
            :func:`aerostab.results.write_npz` (``numpy.savez``, streamed arrays block by block).
        seeds: seeds used (recorded in provenance.json).
    """

    summary: dict[str, Any]
    tables: dict[str, dict[str, Any]] = dataclasses.field(default_factory=dict)
    arrays: dict[str, Any] = dataclasses.field(default_factory=dict)
    npz: dict[str, dict[str, Any]] = dataclasses.field(default_factory=dict)
    seeds: dict[str, Any] = dataclasses.field(default_factory=dict)


class StudyKind:
    """Base of the study kinds. Subclasses set the class attributes and implement ``run``.

    Attributes:
        name: the ``kind:`` value.
        description: one line, shown by ``aerostab list``.
        sections: extra section name → :class:`Section` model (with defaults, or required).
        common_sections: the sections of :class:`StudyBase` that the kind takes, in file
            order; ``None`` (the default): all of them, as declared there. A section that a
            kind does not take is an unknown key in its studies.
        optional_sections: names (common or the kind's own) that may be left out; the kind
            then gets ``None`` for them. A kind section not listed here gets its defaults when
            left out, or is required if some of its keys are.
        outputs_doc: Markdown describing the files and summary keys (for the reference doc).
    """

    name: str = ""
    description: str = ""
    sections: dict[str, type[Section]] = {}
    common_sections: tuple[str, ...] | None = None
    optional_sections: tuple[str, ...] = ()
    outputs_doc: str = ""

    @property
    def taken_common_sections(self) -> tuple[str, ...]:
        """The common sections that studies of this kind may have."""
        return tuple(COMMON_SECTIONS) if self.common_sections is None else tuple(self.common_sections)

    @functools.cached_property
    def study_model(self) -> type[StudyHeader]:
        """The pydantic model of a whole study of this kind."""
        fields = {}
        if self.common_sections is None:
            base = StudyBase
        else:
            base = StudyHeader
            for section_name in self.common_sections:
                field = StudyBase.model_fields[section_name]
                if section_name in self.optional_sections:
                    model = COMMON_SECTIONS[section_name]
                    fields[section_name] = (
                        model | None,
                        option(None, description=field.description, type_text="mapping", default_text="none"),
                    )
                else:
                    fields[section_name] = (field.annotation, copy.copy(field))
        for section_name, model in self.sections.items():
            description = (model.__doc__ or "").strip().splitlines()[0]
            if section_name in self.optional_sections:
                fields[section_name] = (
                    model | None,
                    option(None, description=description, type_text="mapping", default_text="none"),
                )
            elif any(field.is_required() for field in model.model_fields.values()):
                fields[section_name] = (model, option(description=description, type_text="mapping"))
            else:
                fields[section_name] = (
                    model,
                    option(default_factory=model, description=description, type_text="mapping"),
                )
        return create_model(f"{self.name.title().replace('_', '')}Study", __base__=base, **fields)

    def check(self, sections: dict[str, Any]) -> list[tuple[str, str]]:
        """Kind-specific checks on the validated sections of one case (name → section, or None
        for an optional section left out); (path, message) pairs."""
        return []

    def check_study(self, cases) -> list[tuple[str, str]]:
        """Checks across the validated cases (:class:`aerostab.study.loader.ResolvedCase`), e.g.
        that a kind which computes one table has one case; (path, message) pairs."""
        return []

    def size_estimate(self, cases) -> SizeEstimate:
        """What the validated cases ask of the machine (:mod:`aerostab.study.limits`): work, memory, rows.

        The default is nothing; kinds that integrate or write large tables say how much."""
        return SizeEstimate()

    def single_case_issues(self, cases, instead: str) -> list[tuple[str, str]]:
        """For kinds that compute one table from one case: an issue when there are several.

        ``instead`` says what to write instead of cases (e.g. "list the k_s values in moment.k_s").
        """
        if len(cases) <= 1:
            return []
        return [("cases", f"the {self.name} kind runs one case ({instead}), got {len(cases)} cases")]

    def run(self, cases, context: RunContext) -> KindOutputs:
        """Run the resolved cases (:class:`aerostab.study.loader.ResolvedCase`)."""
        raise NotImplementedError

    def plot(self, results_dir: Path) -> list[Path]:
        """Figures from the files saved in ``results_dir``; returns the paths written."""
        return []
