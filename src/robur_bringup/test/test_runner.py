"""robur run's arming: asked once the controller is ready, asked again when unanswered."""
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.task import Future
from std_srvs.srv import SetBool

from robur_bringup.runner import System


class ArmService:
    """Stands in for the /hw_sim/arm client: records requests, answers when told to."""

    def __init__(self):
        self.requests, self.withdrawn = [], []

    def service_is_ready(self):
        return True

    def call_async(self, request):
        assert request.data is True
        future = Future()
        self.requests.append(future)
        return future

    def remove_pending_request(self, future):
        self.withdrawn.append(future)


def report(state):
    return DiagnosticArray(status=[DiagnosticStatus(name='controller', values=[
        KeyValue(key='state', value=state)])])


def runner_arming():
    """A System's arming logic alone, on the stand-in client (no nodes, no DDS)."""
    system = System.__new__(System)
    system.armed, system.controller_state, system._arm_future = False, None, None
    system._arm_client = ArmService()
    return system, system._arm_client


def answer(future, success):
    future.set_result(SetBool.Response(success=success))


def test_arms_once_the_controller_is_ready_and_not_before():
    system, service = runner_arming()
    system._on_diag(report('waiting_for_trajectory'))
    assert service.requests == []
    system._on_diag(report('ready'))
    assert len(service.requests) == 1
    answer(service.requests[0], True)
    assert system.armed
    for state in ('tracking', 'tracking'):
        system._on_diag(report(state))
    assert len(service.requests) == 1 and service.withdrawn == []


def test_an_unanswered_request_is_withdrawn_and_sent_again_at_the_next_report():
    system, service = runner_arming()
    system._on_diag(report('ready'))
    system._on_diag(report('ready'))          # the first one went unanswered
    assert service.withdrawn == service.requests[:1] and len(service.requests) == 2
    answer(service.requests[1], True)
    assert system.armed
    system._on_diag(report('tracking'))
    assert len(service.requests) == 2


def test_a_refused_request_is_asked_again_at_the_next_report():
    system, service = runner_arming()
    system._on_diag(report('ready'))
    answer(service.requests[0], False)         # e.g. a drive still tripped
    assert not system.armed
    system._on_diag(report('ready'))
    assert len(service.requests) == 2 and service.withdrawn == []
    answer(service.requests[1], True)
    assert system.armed
