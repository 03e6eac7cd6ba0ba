"""ROS graph queries shared by the verbs: discovery settling, hidden names, actions.

Without ros2cli's daemon every command starts with an empty view of the graph, so
listing verbs first let discovery settle (see ``settle_discovery``).
"""

import time

from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden

from ros2lite.ros_session import RosSession

DEFAULT_SPIN_TIME = 0.5
QUIET_TIME = 0.3
MAX_EXTRA_WAIT = 3.0

ACTION_INFIX = '/_action/'
ACTION_SERVICE_SUFFIXES = {
    'send_goal': '_SendGoal', 'get_result': '_GetResult', 'cancel_goal': None}
ACTION_TOPIC_SUFFIXES = {'feedback': '_FeedbackMessage', 'status': None}


def add_spin_time_argument(parser):
    parser.add_argument(
        '--spin-time', type=float, default=DEFAULT_SPIN_TIME, metavar='SECONDS',
        help='Minimum time to wait for discovery before answering (default: %(default)s; '
             'there is no daemon)')


def graph_snapshot(node):
    """Hashable summary of what the node currently sees of the graph."""
    return (
        tuple(sorted(node.get_node_names_and_namespaces())),
        tuple((name, tuple(types)) for name, types in node.get_topic_names_and_types()),
        tuple((name, tuple(types)) for name, types in node.get_service_names_and_types()),
    )


def _visible_remote_nodes(node, snapshot):
    """Other nodes that are not hidden (other ros2 commands' nodes do not count)."""
    own = (node.get_name(), node.get_namespace())
    return [entry for entry in snapshot[0] if entry != own and not entry[0].startswith('_')]


def settle_discovery(ros, spin_time=DEFAULT_SPIN_TIME):
    """Spin at least ``spin_time`` s, then until the graph has not changed for a while.

    If no other (non-hidden) node has been seen at all, keep waiting up to MAX_EXTRA_WAIT more
    seconds: Fast DDS sometimes discovers a participant only with its next periodic
    announcement, about 3 s after start.
    """
    start = time.monotonic()
    state = {'snapshot': graph_snapshot(ros.node), 'changed': start}

    def settled():
        now = time.monotonic()
        snapshot = graph_snapshot(ros.node)
        if snapshot != state['snapshot']:
            state['snapshot'] = snapshot
            state['changed'] = now
        elapsed = now - start
        if elapsed < spin_time or now - state['changed'] < QUIET_TIME:
            return False
        return (bool(_visible_remote_nodes(ros.node, snapshot))
                or elapsed >= spin_time + MAX_EXTRA_WAIT)

    ros.wait_for(settled, timeout_sec=spin_time + MAX_EXTRA_WAIT + QUIET_TIME)


def absolute_name(name):
    """Names given on the command line resolve in the root namespace: 'chatter' -> '/chatter'."""
    return name if name.startswith('/') else '/' + name


def wait_for_entity(ros, lookup, spin_time=DEFAULT_SPIN_TIME):
    """Spin until ``lookup()`` finds a named topic/service/node (truthy) or discovery had
    its full chance (spin_time + MAX_EXTRA_WAIT); return the last lookup result."""
    return ros.wait_for(lookup, timeout_sec=spin_time + MAX_EXTRA_WAIT)


def is_hidden_name(name):
    return topic_or_service_is_hidden(name)


def filter_hidden(names_and_types, include_hidden):
    if include_hidden:
        return list(names_and_types)
    return [(name, types) for name, types in names_and_types if not is_hidden_name(name)]


def topic_types(node, topic_name):
    """Types of a topic as currently seen (empty list if unknown)."""
    for name, types in node.get_topic_names_and_types():
        if name == topic_name:
            return list(types)
    return []


def service_types(node, service_name):
    for name, types in node.get_service_names_and_types():
        if name == service_name:
            return list(types)
    return []


def _strip_suffix(type_name, suffix):
    if suffix and type_name.endswith(suffix):
        return type_name[:-len(suffix)]
    return None


def derive_actions(topic_names_and_types, service_names_and_types):
    """Action names and types from the hidden ``<action>/_action/...`` topics and services.

    An action server or client shows up as the services ``<name>/_action/send_goal``
    (type ``pkg/action/X_SendGoal``), ``get_result`` and ``cancel_goal`` and the topics
    ``<name>/_action/feedback`` (``pkg/action/X_FeedbackMessage``) and ``status``.
    Returns a sorted list of (name, [types]).
    """
    actions = {}

    def add(full_name, type_names, suffixes):
        prefix, _, leaf = full_name.rpartition(ACTION_INFIX)
        if not prefix or leaf not in suffixes:
            return
        types = actions.setdefault(prefix, set())
        for type_name in type_names:
            action_type = _strip_suffix(type_name, suffixes[leaf])
            if action_type:
                types.add(action_type)

    for name, types in service_names_and_types:
        add(name, types, ACTION_SERVICE_SUFFIXES)
    for name, types in topic_names_and_types:
        add(name, types, ACTION_TOPIC_SUFFIXES)
    return sorted((name, sorted(types)) for name, types in actions.items() if types)


def get_actions(node):
    return derive_actions(node.get_topic_names_and_types(), node.get_service_names_and_types())



def print_entity_types(lookup_types, spin_time=DEFAULT_SPIN_TIME):
    """`ros2 topic|service type NAME`: print the types `lookup_types(node)` finds; exit code."""
    with RosSession() as ros:
        types = wait_for_entity(ros, lambda: lookup_types(ros.node), spin_time)
    for type_name in types:
        print(type_name)
    return 0 if types else 1


def print_entities_of_type(list_names_and_types, wanted_type, include_hidden, count_only,
                           spin_time=DEFAULT_SPIN_TIME):
    """`ros2 topic|service find TYPE`: print the names (or their count) of that type."""
    with RosSession() as ros:
        settle_discovery(ros, spin_time)
        entities = filter_hidden(list_names_and_types(ros.node), include_hidden)
    names = [name for name, types in entities if wanted_type in types]
    if count_only:
        print(len(names))
    else:
        for name in names:
            print(name)
    return 0
