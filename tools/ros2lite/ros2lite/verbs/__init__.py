"""The verbs ros2lite implements: name -> (description, sub-verbs or None).

Kept as plain data so that the command line can be checked (and unsupported ros2cli
verbs reported) before any verb module, and thus rclpy, is imported.
"""

VERBS = {
    'action': ('Various action related sub-commands', ('list', 'send_goal')),
    'interface': ('Show information about ROS interfaces',
                  ('list', 'package', 'packages', 'show')),
    'node': ('Various node related sub-commands', ('info', 'list')),
    'pkg': ('Various package related sub-commands', ('executables', 'list', 'prefix')),
    'run': ('Run a package specific executable', None),
    'service': ('Various service related sub-commands', ('call', 'find', 'list', 'type')),
    'topic': ('Various topic related sub-commands',
              ('echo', 'find', 'hz', 'info', 'list', 'pub', 'type')),
}
