"""Namespaces and node names a user gives, checked with rclpy's own validators before anything
connects: a bad one is refused with the reason rcl would give, in one line, not a traceback
from deep inside a subscription or a service client."""

__all__ = ['namespace_problem', 'node_path_problem']


def _reason(exc) -> str:
    return str(exc).splitlines()[0].split(': ', 1)[-1].rstrip(':')


def namespace_problem(namespace: str) -> str:
    """'' if ``namespace`` (absolute, or relative to the root) is a valid ROS namespace, else
    why not."""
    from rclpy.exceptions import InvalidNamespaceException
    from rclpy.validate_namespace import validate_namespace

    absolute = namespace if namespace.startswith('/') else '/' + namespace
    try:
        validate_namespace(absolute.rstrip('/') or '/')
    except InvalidNamespaceException as exc:
        return _reason(exc)
    return ''


def node_path_problem(path: str) -> str:
    """'' if ``path`` (a node name, or ``sub/namespace/name`` relative to a node set's
    namespace) names a node validly, else why not."""
    from rclpy.exceptions import InvalidNodeNameException
    from rclpy.validate_node_name import validate_node_name

    namespace, _, name = path.strip('/').rpartition('/')
    if namespace:
        problem = namespace_problem(namespace)
        if problem:
            return problem
    try:
        validate_node_name(name)
    except InvalidNodeNameException as exc:
        return _reason(exc)
    return ''
