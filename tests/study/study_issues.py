"""The issues a study is refused with: shared by the kinds' tests of bad input."""

import pytest

from aerostab.study import StudyError, load_study


def study_issues(study, overrides=()) -> list[str]:
    """``load_study(study, overrides)`` must raise :class:`StudyError`; its issue lines."""
    with pytest.raises(StudyError) as error:
        load_study(study, overrides)
    return error.value.issues
