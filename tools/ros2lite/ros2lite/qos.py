"""QoS command line options and publisher-compatible subscription QoS, as in ros2cli."""

from rclpy.qos import (
    QoSDurabilityPolicy,
    QoSHistoryPolicy,
    QoSPresetProfiles,
    QoSProfile,
    QoSReliabilityPolicy,
)


def add_qos_arguments(parser, entity, default_profile):
    profiles = QoSPresetProfiles.short_keys()
    parser.add_argument(
        '--qos-profile', choices=profiles, default=None,
        help=f'Quality of service preset profile to {entity} with (default: {default_profile})')
    parser.add_argument(
        '--qos-depth', metavar='N', type=int, default=None,
        help='Queue size setting to use (overrides the depth of --qos-profile)')
    parser.add_argument(
        '--qos-history', choices=QoSHistoryPolicy.short_keys(), default=None,
        help='History of samples setting to use (overrides --qos-profile)')
    parser.add_argument(
        '--qos-reliability', choices=QoSReliabilityPolicy.short_keys(), default=None,
        help='Quality of service reliability setting to use (overrides --qos-profile)')
    parser.add_argument(
        '--qos-durability', choices=QoSDurabilityPolicy.short_keys(), default=None,
        help='Quality of service durability setting to use (overrides --qos-profile)')


def _base_profile(args, default_profile):
    preset = QoSPresetProfiles.get_from_short_key(args.qos_profile or default_profile)
    return QoSProfile(
        history=preset.history, depth=preset.depth, reliability=preset.reliability,
        durability=preset.durability, lifespan=preset.lifespan, deadline=preset.deadline,
        liveliness=preset.liveliness,
        liveliness_lease_duration=preset.liveliness_lease_duration)


def apply_overrides(profile, args):
    if args.qos_history is not None:
        profile.history = QoSHistoryPolicy.get_from_short_key(args.qos_history)
    if args.qos_depth is not None:
        profile.depth = args.qos_depth
    if args.qos_reliability is not None:
        profile.reliability = QoSReliabilityPolicy.get_from_short_key(args.qos_reliability)
    if args.qos_durability is not None:
        profile.durability = QoSDurabilityPolicy.get_from_short_key(args.qos_durability)
    return profile


def publisher_qos(args):
    """QoS for ``topic pub``: ros2cli's reliable/transient_local/depth 1, or --qos-profile;
    then the explicit --qos-* overrides."""
    if args.qos_profile is not None:
        profile = _base_profile(args, 'default')
    else:
        profile = QoSProfile(depth=1, reliability=QoSReliabilityPolicy.RELIABLE,
                             durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)
    return apply_overrides(profile, args)


def has_policy_overrides(args):
    return any(value is not None for value in (
        args.qos_history, args.qos_depth, args.qos_reliability, args.qos_durability))


def compatible_qos_for_publishers(publisher_qos_profiles, base=None):
    """Subscription QoS that matches all given publisher QoS profiles.

    Any best-effort publisher -> best effort (reliable would not match it); transient
    local only if every publisher is transient local (then late joiners get the latched
    samples), otherwise volatile.  With no publishers, ``base`` is returned unchanged.
    """
    profile = base if base is not None else QoSProfile(depth=10)
    profiles = list(publisher_qos_profiles)
    if not profiles:
        return profile
    if all(p.reliability == QoSReliabilityPolicy.RELIABLE for p in profiles):
        profile.reliability = QoSReliabilityPolicy.RELIABLE
    else:
        profile.reliability = QoSReliabilityPolicy.BEST_EFFORT
    if all(p.durability == QoSDurabilityPolicy.TRANSIENT_LOCAL for p in profiles):
        profile.durability = QoSDurabilityPolicy.TRANSIENT_LOCAL
    else:
        profile.durability = QoSDurabilityPolicy.VOLATILE
    return profile


def subscription_qos(node, topic_name, args):
    """QoS for ``topic echo``, as ros2cli chooses it.

    Start from --qos-profile (default sensor_data); unless a policy is given explicitly
    (--qos-reliability, --qos-durability, --qos-depth, --qos-history), adapt reliability
    and durability to the publishers currently seen on the topic.
    """
    base = _base_profile(args, 'sensor_data')
    if has_policy_overrides(args):
        return apply_overrides(base, args)
    publishers = node.get_publishers_info_by_topic(topic_name)
    return compatible_qos_for_publishers((info.qos_profile for info in publishers), base)
