"""A stop signal must end the mission even when the exception its handler raises is lost: Python
drops an exception raised inside a finalizer (rclpy's Future.__del__ in one CI run), so the
mission's loops check the request too."""
import gc
import signal

import pytest

from fleet_mission.mission import Interrupted, MissionRun, StopRequest


class _Finalized:
    def __init__(self, stop_request: StopRequest):
        self.stop_request = stop_request

    def __del__(self):
        self.stop_request.request(signal.SIGTERM)     # raises, and Python prints and drops it


def test_a_request_raises_at_once_and_keeps_its_signal():
    stop_request = StopRequest()
    stop_request.check()                               # nothing requested: no exception
    with pytest.raises(Interrupted):
        stop_request.request(signal.SIGINT)
    assert stop_request.signal == signal.SIGINT


@pytest.mark.filterwarnings('ignore::pytest.PytestUnraisableExceptionWarning')
def test_a_request_lost_in_a_finalizer_is_still_seen_by_the_next_check():
    stop_request = StopRequest()
    _Finalized(stop_request)
    gc.collect()
    assert stop_request.signal == signal.SIGTERM       # the exception is gone, the request is not
    with pytest.raises(Interrupted):
        stop_request.check()


def test_the_mission_loops_check_the_request():
    # Every loop of a mission (start-up, follow, the recorded end) goes through _check_processes.
    run = MissionRun.__new__(MissionRun)               # no scenario, no processes: only the check
    run.stop_request = StopRequest()
    run.stop_request.signal = signal.SIGTERM
    with pytest.raises(Interrupted):
        run._check_processes(recorder_may_exit=True)
