"""Render an interface definition the way ``ros2 interface show`` does.

The top-level file is printed as written (comments and blank lines kept); each field
of a message type is followed by that type's definition, indented by one tab per
level, without comments or blank lines (``all_comments`` keeps them, ``no_comments``
drops them at the top level too).
"""

from rosidl_adapter.parser import parse_message_string

from ros2lite.interface_types import InterfaceTypeError, get_interface_path, resolve_interface_name

SEPARATOR = '---'


class _Line:
    """One line of a .msg/.srv/.action file, parsed with rosidl_adapter."""

    def __init__(self, package, name, text):
        self.text = text
        self.spec = None
        if text.strip() != SEPARATOR:
            try:
                self.spec = parse_message_string(package, name, text)
            except Exception as exc:  # rosidl_adapter raises several ad-hoc types
                raise InterfaceTypeError(
                    f"Could not parse line {text!r} of {package}/{name}: {exc}") from exc

    @property
    def member(self):
        if self.spec is None:
            return None
        if self.spec.fields:
            return self.spec.fields[0]
        if self.spec.constants:
            return self.spec.constants[0]
        return None

    def is_comment_or_blank(self):
        return self.spec is not None and self.member is None

    def definition(self):
        """The line without its trailing comment."""
        member = self.member
        comments = member.annotations.get('comment') if member is not None else None
        if comments and comments[0]:
            index = self.text.rfind(comments[0])
            if index > 0:
                return self.text[:index].rstrip().rstrip('#').rstrip()
        return self.text.rstrip()

    def nested_type(self):
        """'pkg/msg/Name' if the line is a field of a message type, else None."""
        if self.spec is None or not self.spec.fields:
            return None
        field_type = self.spec.fields[0].type
        if field_type.is_primitive_type():
            return None
        return f'{field_type.pkg_name}/msg/{field_type.type}'


def _read_lines(full_name):
    package, _, name = full_name.split('/')
    with open(get_interface_path(full_name), encoding='utf-8') as handle:
        return [_Line(package, name, raw.rstrip()) for raw in handle]


def _resolve_nested(full_name):
    try:
        get_interface_path(full_name)
        return full_name
    except (InterfaceTypeError, LookupError):
        # Old-style 'Header' inside another package means std_msgs/Header.
        if full_name.endswith('/msg/Header'):
            return 'std_msgs/msg/Header'
        raise


def render_interface(type_string, *, all_comments=False, no_comments=False):
    """Return the text ``ros2 interface show TYPE`` prints (without the final newline)."""
    output = []
    _render(resolve_interface_name(type_string), output, show_comments=not no_comments,
            show_nested_comments=all_comments, indent=0)
    return '\n'.join(output)


def _render(full_name, output, *, show_comments, show_nested_comments, indent):
    for line in _read_lines(full_name):
        if show_comments:
            text = line.text
        elif not line.text.strip() or line.is_comment_or_blank():
            text = None
        else:
            text = line.definition()
        if text is not None:
            output.append('\t' * indent + text if text else '')
        nested = line.nested_type()
        if nested:
            _render(_resolve_nested(nested), output, show_comments=show_nested_comments,
                    show_nested_comments=show_nested_comments, indent=indent + 1)
