"""ROS messages as plain Python values and as the YAML `ros2 topic echo` prints."""
import array

import yaml


def to_plain(value):
    """A message (rclpy class) as nested dicts/lists of numbers, strings and booleans."""
    fields = getattr(value, 'get_fields_and_field_types', None)
    if fields is not None:
        # A single `byte` field is a length-1 bytes object in rclpy: show it as its number.
        return {name: getattr(value, name)[0] if kind == 'octet' else to_plain(getattr(value, name))
                for name, kind in fields().items()}
    if isinstance(value, (bytes, bytearray)):
        return list(value)
    if isinstance(value, (list, tuple, array.array)) or _is_ndarray(value):
        return [to_plain(v) for v in value]
    if hasattr(value, 'item') and not isinstance(value, (str, int, float, bool)):
        return value.item()  # numpy scalar
    return value


def _is_ndarray(value) -> bool:
    return type(value).__name__ == 'ndarray'


def plain_like(obj, template):
    """``obj`` (a message from any reader: rosbags, mcap_ros2...) shaped like ``template``.

    ``template`` is `to_plain` of a message of the same type; attributes are looked up by its
    field names, so readers' own extra attributes are ignored.
    """
    if isinstance(template, dict):
        return {k: plain_like(getattr(obj, k), v) for k, v in template.items()}
    if isinstance(template, list):
        inner = template[0] if template else None
        return [plain_like(v, inner) for v in obj]
    return to_plain(obj)


def field(plain, path: str):
    """The value at ``a.b.c`` (list indices allowed) of a plain message; KeyError if absent."""
    value = plain
    for part in path.split('.'):
        if isinstance(value, dict) and part in value:
            value = value[part]
        elif isinstance(value, list) and part.isdigit() and int(part) < len(value):
            value = value[int(part)]
        else:
            raise KeyError(path)
    return value


def to_yaml(plain) -> str:
    """Block-style YAML as `ros2 topic echo` prints (field order kept, lists as ``- x``)."""
    if not isinstance(plain, (dict, list)):
        text = yaml.safe_dump(plain, default_flow_style=False, allow_unicode=True)
        return text.removesuffix('...\n')
    return yaml.safe_dump(plain, default_flow_style=False, sort_keys=False,
                          allow_unicode=True, width=float('inf'))
