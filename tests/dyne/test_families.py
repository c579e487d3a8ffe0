"""The DynE task families: every task has an id, the source task comes first."""

from __future__ import annotations

import pytest

from frugalrl.core.errors import InputError
from frugalrl.dyne.families import FAMILIES, TASK_IDS, family_of


def test_every_task_has_one_family_and_an_id():
    tasks = [t for family in FAMILIES.values() for t in family]
    assert sorted(tasks) == sorted(TASK_IDS)
    assert FAMILIES["reacher"][0] == "ReacherVertical" and FAMILIES["7dof"][0] == "Pusher"
    assert [family_of(t) for t in ("ReacherPush", "Thrower")] == ["reacher", "7dof"]
    with pytest.raises(InputError, match="^task"):
        family_of("Hopper")
