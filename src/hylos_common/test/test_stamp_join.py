"""The lock-step join by stamp, without ROS: answers oldest first, repeats, out-of-order
triggers and skipped stamps reported."""

from hylos_common.stamp_join import StampedBuffer, StampJoin, answered_before


def make_join(size=8):
    planes = StampedBuffer()
    rejected = []
    join = StampJoin('posture', planes.find, lambda reason, detail: rejected.append(reason),
                     size=size)
    return join, planes, rejected


def test_a_trigger_waits_for_its_inputs_whatever_the_order():
    join, planes, rejected = make_join()
    assert join.add(10, 'p10', republish=lambda: None)
    assert join.pop_ready() is None and join       # no plane of 10 yet
    planes.add(10, 'n10')
    assert join.pop_ready() == (10, 'p10', 'n10')
    assert not join and not rejected


def test_complete_stamps_go_oldest_first_and_older_pending_ones_are_reported():
    join, planes, rejected = make_join()
    for stamp in (10, 20, 30):
        join.add(stamp, f'p{stamp}', republish=lambda: None)
    planes.add(20, 'n20')
    planes.add(30, 'n30')
    assert join.first_ready() == (20, 'p20', 'n20')   # not taken yet
    assert join.pop_ready()[0] == 20
    assert rejected == ['unpaired']                  # 10 never got its plane
    assert join.pop_ready()[0] == 30 and not join


def test_answered_stamps_are_repeated_or_refused():
    join, planes, rejected = make_join()
    join.last_answered = 20
    repeats = []
    assert not join.add(20, 'again', republish=lambda: repeats.append(20))
    assert not join.add(10, 'late', republish=lambda: repeats.append(10))
    assert repeats == [20] and rejected == ['out_of_order'] and not join
    assert join.add(30, 'p30', republish=lambda: None)


def test_newest_is_the_newest_trigger_queued_until_a_reset():
    join, planes, rejected = make_join(size=2)
    assert join.newest is None
    for stamp in (10, 30, 20):
        join.add(stamp, stamp, republish=lambda: None)
    assert join.newest == 30
    planes.add(30, 'n30')
    assert join.pop_ready()[0] == 30
    join.last_answered = 30
    join.add(30, 'again', republish=lambda: None)     # a repeat, not queued
    join.add(25, 'late', republish=lambda: None)      # out of order, not queued
    assert join.newest == 30
    join.reset()
    assert join.newest is None


def test_the_oldest_of_too_many_waiting_is_dropped_and_reported():
    join, planes, rejected = make_join(size=2)
    for stamp in (10, 20, 30):
        join.add(stamp, stamp, republish=lambda: None)
    assert rejected == ['unpaired']
    planes.add(10, 'n10')
    assert join.pop_ready() is None


def test_answered_before_without_a_last_answer():
    assert not answered_before(5, None, lambda: None, lambda *_: None, 'odom')
