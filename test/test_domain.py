"""The domain picker sees another run's node and steps over its domain."""
import random

import pytest

rclpy = pytest.importorskip("rclpy")

from sfp_ros.ros.domain import FIRST, LAST, free_domain_id, nodes_on  # noqa: E402

pytestmark = pytest.mark.ros


class FirstThen(random.Random):
    """sample() that puts ``first`` ahead of a seeded shuffle (the busy domain is tried first)."""

    def __init__(self, first: int) -> None:
        super().__init__(0)
        self.first = first

    def sample(self, population, k):
        rest = [d for d in super().sample(population, len(population)) if d != self.first]
        return [self.first, *rest][:k]


@pytest.fixture
def other_run():
    """A node on a domain of its own, as another test run's bridge would be."""
    from rclpy.context import Context
    domain_id = random.Random(7).randint(FIRST, LAST)
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    node = rclpy.create_node("other_run_bridge", context=context)
    yield domain_id
    node.destroy_node()
    rclpy.try_shutdown(context=context)


def test_a_domain_with_another_runs_node_is_busy_and_skipped(other_run):
    assert "/other_run_bridge" in nodes_on(other_run, listen=3.0)
    picked = free_domain_id(FirstThen(other_run), tries=3, listen=3.0)
    assert picked != other_run and FIRST <= picked <= LAST
    assert nodes_on(picked, listen=0.5) == []


def test_no_free_domain_names_what_it_found(other_run):
    class Only(FirstThen):
        def sample(self, population, k):
            return [self.first] * k
    with pytest.raises(ValueError, match="other_run_bridge"):
        free_domain_id(Only(other_run), tries=2, listen=3.0)
