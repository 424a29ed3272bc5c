"""Client of the lifecycle services of a managed node (/NODE/change_state, get_state,
get_available_transitions)."""
from __future__ import annotations

from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetAvailableTransitions, GetState

from kb_ros2cli.api.param_client import ParamClient, ParamError, node_path

TRANSITIONS = {
    "configure": Transition.TRANSITION_CONFIGURE,
    "activate": Transition.TRANSITION_ACTIVATE,
    "deactivate": Transition.TRANSITION_DEACTIVATE,
    "cleanup": Transition.TRANSITION_CLEANUP,
    "shutdown": Transition.TRANSITION_UNCONFIGURED_SHUTDOWN,
}
GOALS = {"configure": "inactive", "activate": "active", "deactivate": "inactive", "cleanup": "unconfigured",
         "shutdown": "finalized"}  # the state each transition ends in when it succeeds
SHUTDOWN_FROM = {"inactive": Transition.TRANSITION_INACTIVE_SHUTDOWN,  # else the unconfigured one
                 "active": Transition.TRANSITION_ACTIVE_SHUTDOWN}


class LifecycleClient(ParamClient):
    """Shares ParamClient's service plumbing (clients per service, timeouts, clear errors)."""

    def state(self, target: str) -> str:
        return self._call(target, GetState, "get_state", GetState.Request()).current_state.label

    def change(self, target: str, transition: str):
        """Trigger a transition by name (shutdown: the one from the current state, as ros2
        lifecycle does); raises ParamError when the node refuses or fails it. The request is sent
        once: sent again after a lost reply, a transition that took place is refused (a second
        configure, from inactive). Without a reply, the node's state tells whether it took place
        (no transition starts from its goal state: a refused one never looks done)."""
        start, goal = self.state(target), GOALS[transition]
        tid = SHUTDOWN_FROM.get(start, TRANSITIONS[transition]) if transition == "shutdown" else TRANSITIONS[transition]

        def took_place():
            return ChangeState.Response(success=True) if start != goal and self.state(target) == goal else None

        request = ChangeState.Request(transition=Transition(id=tid))
        if not self._call(target, ChangeState, "change_state", request, idempotent=False, effect=took_place).success:
            raise ParamError(f"{node_path(target)} could not {transition} (state: {self.state(target)})")

    def transitions(self, target: str) -> list:
        """The transitions the node can take from its current state (TransitionDescription)."""
        request = GetAvailableTransitions.Request()
        return list(self._call(target, GetAvailableTransitions, "get_available_transitions", request)
                    .available_transitions)
