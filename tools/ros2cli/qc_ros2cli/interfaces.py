"""Interface types and definition files through the ament index, as rosidl_runtime_py finds them
for ros2cli (rosidl_runtime_py/get_interfaces.py, Jazzy).

A package's ``rosidl_interfaces`` resource lists its files (``msg/Bool.idl``, ``msg/Bool.msg``,
``srv/...``, ``action/...``); a name holding ``_`` is hidden. The files themselves are under
``<prefix>/share/<package>/``.
"""

import os

from ament_index_python import get_resource, get_resources, has_resource

#: Kind (namespace) -> the suffixes of its definition files.
_SUFFIXES = {'msg': ('.idl', '.msg'), 'srv': ('.idl', '.srv'), 'action': ('.idl', '.action')}


def interface_names(kind):
    """``{package: [sorted 'msg/Name'...]}`` of one kind (``msg``, ``srv`` or ``action``).

    Packages without an interface of that kind are left out.
    """
    found = {}
    for package in get_resources('rosidl_interfaces'):
        content, _ = get_resource('rosidl_interfaces', package)
        names = {entry.rsplit('.', 1)[0] for entry in content.splitlines()
                 if '_' not in entry and entry.startswith(kind + '/')
                 and entry.endswith(_SUFFIXES[kind])}
        if names:
            found[package] = sorted(names)
    return found


def interface_path(name):
    """The definition file of ``pkg/msg/Name`` (suffix from the namespace, else ``.idl``).

    Raises ValueError for a malformed name and LookupError for an unknown package or interface,
    with rosidl_runtime_py's ``get_interface_path`` messages.
    """
    parts = name.split('/')
    if len(parts) < 2:
        raise ValueError(f"Invalid name '{name}'. Expected at least two parts separated by '/'")
    if not all(parts):
        raise ValueError(f"Invalid name '{name}'. Must not contain empty parts")
    if '..' in parts:
        raise ValueError(f"Invalid name '{name}'. Must not contain '..'")
    prefix = has_resource('packages', parts[0])
    if not prefix:
        raise LookupError(f"Unknown package '{parts[0]}'")
    path = os.path.join(prefix, 'share', name)
    if '.' not in parts[-1]:
        with_namespace_suffix = f'{path}.{parts[-2]}'
        if os.path.exists(with_namespace_suffix):
            return with_namespace_suffix
        path += '.idl'
    if not os.path.exists(path):
        raise LookupError(f"Could not find the interface '{path}'")
    return path
