"""Message <-> dict/YAML conversion and ros2cli-style formatting (no DDS involved)."""

import array
import math

import numpy
import pytest
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point, PoseStamped
from rclpy.serialization import deserialize_message, serialize_message
from ros2lite.message_csv import message_to_csv
from ros2lite.message_yaml import (
    MessageFieldError,
    message_from_yaml,
    message_to_ordereddict,
    message_to_yaml,
    parse_yaml_mapping,
    set_message_fields,
)
from sensor_msgs.msg import CameraInfo, Imu, JointState
from std_msgs.msg import (
    Bool,
    Byte,
    Char,
    Empty,
    Float32,
    Float64,
    Header,
    Int8,
    String,
    UInt8MultiArray,
)
from std_srvs.srv import SetBool
from trajectory_msgs.msg import JointTrajectory

JOINT_STATE_YAML = """\
header:
  stamp:
    sec: 12
    nanosec: 500
  frame_id: base_link
name:
- shoulder
- elbow
position:
- 0.1
- 1.5e-05
velocity: []
effort:
- -2.0
- 0.0
"""


def joint_state():
    return JointState(
        header=Header(stamp=Time(sec=12, nanosec=500), frame_id='base_link'),
        name=['shoulder', 'elbow'], position=[0.1, 1.5e-05], effort=[-2.0, 0.0])


def test_joint_state_yaml_is_formatted_like_ros2cli():
    assert message_to_yaml(joint_state()) == JOINT_STATE_YAML


@pytest.mark.parametrize('value, text', [
    (0.0, 'data: 0.0\n'),
    (1.5, 'data: 1.5\n'),
    (1.5e-05, 'data: 1.5e-05\n'),
    (1e-05, 'data: 1.0e-05\n'),   # PyYAML (and so ros2cli) writes 1.0e-05 for repr 1e-05
    (-3.25, 'data: -3.25\n'),
    (1e20, 'data: 1.0e+20\n'),
    (float('inf'), 'data: .inf\n'),
    (float('-inf'), 'data: -.inf\n'),
])
def test_float_rendering(value, text):
    assert message_to_yaml(Float64(data=value)) == text


def test_received_float32_shows_its_exact_value_like_ros2cli():
    # A float32 that went over the wire comes back as the nearest float32.
    received = deserialize_message(serialize_message(Float32(data=0.1)), Float32)
    assert message_to_yaml(received) == 'data: 0.10000000149011612\n'


def test_nan_is_rendered_as_yaml_nan():
    assert message_to_yaml(Float64(data=math.nan)) == 'data: .nan\n'


@pytest.mark.parametrize('value, text', [
    ('hello', 'data: hello\n'),
    ('', "data: ''\n"),
    ('hello: 1', "data: 'hello: 1'\n"),
    ("it's: x", "data: 'it''s: x'\n"),
    ('123', "data: '123'\n"),
    ('true', "data: 'true'\n"),
    ('- item', "data: '- item'\n"),
])
def test_string_quoting_matches_pyyaml_as_ros2cli(value, text):
    assert message_to_yaml(String(data=value)) == text


def test_scalars_of_other_types():
    assert message_to_yaml(Bool(data=True)) == 'data: true\n'
    assert message_to_yaml(Int8(data=-5)) == 'data: -5\n'
    assert message_to_yaml(Byte(data=b'\x05')) == 'data: "\\x05"\n'
    assert message_to_yaml(Empty()) == '{}\n'


def test_fixed_size_numpy_array_prints_one_item_per_line():
    imu = Imu()
    imu.orientation_covariance[0] = -1.0
    text = message_to_yaml(imu)
    block = text.split('orientation_covariance:\n', 1)[1].split('angular_velocity:', 1)[0]
    assert block == '- -1.0\n' + '- 0.0\n' * 8


def test_uint8_sequence_is_a_list_of_ints():
    text = message_to_yaml(UInt8MultiArray(data=[1, 255]))
    assert text.endswith('data:\n- 1\n- 255\n')


def test_nested_sequences_of_messages():
    diagnostics = DiagnosticArray(status=[DiagnosticStatus(
        level=b'\x01', name='motor', values=[KeyValue(key='temp', value='41')])])
    assert message_to_yaml(diagnostics).endswith(
        "status:\n"
        "- level: \"\\x01\"\n"
        "  name: motor\n"
        "  message: ''\n"
        "  hardware_id: ''\n"
        "  values:\n"
        "  - key: temp\n"
        "    value: '41'\n")


def test_no_arr_and_truncate_length():
    info = CameraInfo(d=[1.0, 2.0, 3.0])
    text = message_to_yaml(info, no_arr=True)
    assert "d: '<sequence type: double, length: 3>'\n" in text
    assert "k: '<array type: double[9]>'\n" in text
    truncated = message_to_yaml(info, truncate_length=2)
    assert 'd:\n- 1.0\n- 2.0\n- \'...\'\n' in truncated
    assert message_to_yaml(String(data='abcdef'), truncate_length=3) == 'data: abc...\n'
    assert message_to_yaml(String(data='abcdef'), no_str=True) == "data: '<string length: <6>>'\n"


def test_flow_style_flows_collections():
    assert message_to_yaml(JointState(name=['a', 'b']), flow_style=True).count('[a, b]') == 1


def test_ordereddict_keeps_field_order_and_plain_types():
    d = message_to_ordereddict(CameraInfo())
    assert list(d) == ['header', 'height', 'width', 'distortion_model', 'd', 'k', 'r', 'p',
                       'binning_x', 'binning_y', 'roi']
    assert type(d['k']) is list and type(d['k'][0]) is float


@pytest.mark.parametrize('msg', [
    joint_state(),
    CameraInfo(k=[float(i) for i in range(9)], d=[0.5], distortion_model='plumb_bob'),
    DiagnosticArray(status=[DiagnosticStatus(level=b'\x02', values=[KeyValue(key='a')])]),
    PoseStamped(),
    UInt8MultiArray(data=[0, 7, 255]),
    Char(data=65),
    Byte(data=b'\xff'),
    Empty(),
])
def test_round_trip_through_dict_and_yaml(msg):
    again, _ = message_from_yaml(type(msg), message_to_yaml(msg))
    assert again == msg
    other = type(msg)()
    set_message_fields(other, message_to_ordereddict(msg))
    assert other == msg


def test_yaml_from_the_command_line_with_nested_fields_and_sequences():
    msg, _ = message_from_yaml(
        JointState, "{name: ['a'], position: [0.1], header: {frame_id: odom, stamp: {sec: 3}}}")
    assert msg.name == ['a']
    assert isinstance(msg.position, array.array) and list(msg.position) == [0.1]
    assert msg.header.frame_id == 'odom' and msg.header.stamp.sec == 3


def test_integers_are_accepted_for_float_fields_and_arrays():
    msg, _ = message_from_yaml(Point, '{x: 1, y: 2.5}')
    assert msg.x == 1.0 and isinstance(msg.x, float) and msg.y == 2.5
    info, _ = message_from_yaml(CameraInfo, '{k: [1, 0, 0, 0, 1, 0, 0, 0, 1]}')
    assert isinstance(info.k, numpy.ndarray) and info.k.dtype == numpy.float64
    assert info.k.tolist() == [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]


def test_sequence_of_messages_from_yaml():
    trajectory, _ = message_from_yaml(
        JointTrajectory,
        '{joint_names: [j1], points: [{positions: [0.5], time_from_start: {sec: 1}}]}')
    assert trajectory.points[0].positions.tolist() == [0.5]
    assert trajectory.points[0].time_from_start.sec == 1


def test_non_string_scalars_become_strings_like_ros2cli():
    msg, _ = message_from_yaml(String, 'data: 12')
    assert msg.data == '12'


def test_service_request_from_yaml():
    request, _ = message_from_yaml(SetBool.Request, '{data: true}')
    assert request.data is True


@pytest.mark.parametrize('text, fragment', [
    ('{dta: hi}', "Unknown field 'dta' for std_msgs/msg/String (fields: data)"),
])
def test_unknown_field_is_a_clear_error(text, fragment):
    with pytest.raises(MessageFieldError) as info:
        message_from_yaml(String, text)
    assert fragment in str(info.value)


def test_unknown_nested_field_names_its_path():
    with pytest.raises(MessageFieldError, match=r"Unknown field 'header\.stamp\.secs'"):
        message_from_yaml(JointState, '{header: {stamp: {secs: 1}}}')


@pytest.mark.parametrize('msg_class, text, fragment', [
    (Point, '{x: abc}', "Field 'x' expects a number"),
    (Int8, '{data: 200}', 'out of range for int8'),
    (Int8, '{data: 1.5}', "Field 'data' expects an integer"),
    (Bool, '{data: maybe}', "Field 'data' expects true or false"),
    (CameraInfo, '{k: [1, 2]}', "Field 'k' is a fixed array of 9 items, got 2"),
    (JointState, '{position: 0.5}', "Field 'position' expects a list"),
    (JointState, '{header: 5}', "Field 'header' (std_msgs/msg/Header) expects a mapping"),
    (JointTrajectory, '{points: [{positions: [x]}]}', "Field 'points[0].positions[0]'"),
])
def test_type_errors_name_the_field(msg_class, text, fragment):
    with pytest.raises(MessageFieldError) as info:
        message_from_yaml(msg_class, text)
    assert fragment in str(info.value)


@pytest.mark.parametrize('text', ['[1, 2]', 'just text', '{a: [}'])
def test_values_must_be_a_yaml_mapping(text):
    with pytest.raises(MessageFieldError):
        parse_yaml_mapping(text)


def test_empty_values_mean_defaults():
    assert parse_yaml_mapping('') == {} and parse_yaml_mapping('{}') == {}
    msg, _ = message_from_yaml(JointState, '')
    assert msg == JointState()


def test_header_auto_and_time_now_are_stamped_later():
    msg, stamper = message_from_yaml(
        JointState, '{header: auto, name: [a]}', allow_stamps=True)
    assert stamper
    stamper(Time(sec=7, nanosec=9))
    assert msg.header.stamp == Time(sec=7, nanosec=9) and msg.name == ['a']
    stamped, stamper = message_from_yaml(Header, '{stamp: now, frame_id: map}', allow_stamps=True)
    stamper(Time(sec=1))
    assert stamped.stamp.sec == 1 and stamped.frame_id == 'map'
    with pytest.raises(MessageFieldError):
        message_from_yaml(Header, '{stamp: now}')


def test_csv_is_one_line_of_all_fields():
    assert message_to_csv(joint_state()) == '12,500,base_link,shoulder,elbow,0.1,1.5e-05,,-2.0,0.0'
    assert message_to_csv(Bool(data=True)) == 'True'
