"""The reference's clock and the joints parameter (cyl_arm_smc.reference_clock)."""

import pytest

from cyl_arm_smc.reference_clock import joints_of
from cyl_arm_smc.reference_clock import ReferenceClock
from cyl_arm_smc.reference_clock import timeout_of


SYSTEM_CLOCK_NS = 1_766_300_000_123_456_789  # a stamp of an arm's system clock


def test_the_first_state_is_the_reference_s_t_zero():
    clock = ReferenceClock()
    assert clock.time_of(SYSTEM_CLOCK_NS) == (0.0, True)
    assert clock.time_of(SYSTEM_CLOCK_NS + 1_000_000) == (0.001, False)
    assert clock.time_of(SYSTEM_CLOCK_NS + 2_500_000_000) == (2.5, False)


def test_a_stamp_that_goes_back_starts_the_reference_over():
    clock = ReferenceClock()
    clock.time_of(5_000_000)
    clock.time_of(6_000_000)
    assert clock.time_of(6_000_000) == (0.001, False)  # the same state again
    assert clock.time_of(2_000_000) == (0.0, True)
    assert clock.time_of(3_000_000) == (0.001, False)


def test_a_restart_makes_the_next_state_t_zero():
    clock = ReferenceClock()
    clock.time_of(5_000_000)
    clock.restart()
    assert clock.time_of(9_000_000) == (0.0, True)


def test_the_sim_s_episodes_get_the_times_of_their_stamps_bit_for_bit():
    """An episode starts at stamp 0: t is stamp / 1e9, the time the twin computes."""
    for origin in ('first_state', 'stamp'):
        clock = ReferenceClock(origin)
        for k in range(0, 20_000, 7):
            t, _ = clock.time_of(k * 1_000_000)
            assert t == (k * 1_000_000) / 1e9


def test_the_stamp_origin_takes_the_stamp_as_it_is():
    clock = ReferenceClock('stamp')
    assert clock.time_of(3_000_000) == (0.003, True)
    assert clock.time_of(1_000_000) == (0.001, True)  # back: the memory goes


def test_an_unknown_origin_is_refused_by_name():
    with pytest.raises(ValueError, match='time_origin must be one of'):
        ReferenceClock('wall')


@pytest.mark.parametrize('value', [['a', 'b'], ['a', 'b', 'b'], ['a', '', 'c'],
                                   ['a', 'b', 'c', 'd'], 'abc'])
def test_joints_needs_three_distinct_names(value):
    with pytest.raises(ValueError, match='joints needs 3 distinct joint names'):
        joints_of(value)


def test_joints_keeps_the_order_given():
    assert joints_of(['lift', 'base', 'reach']) == ['lift', 'base', 'reach']


@pytest.mark.parametrize('value', [-0.1, float('nan'), float('inf')])
def test_a_state_timeout_must_be_finite_and_not_negative(value):
    with pytest.raises(ValueError, match='state_timeout must be finite and >= 0'):
        timeout_of(value)
