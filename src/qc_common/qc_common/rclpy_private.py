"""The private rclpy names the fast spinner uses, in one place, checked before use.

``LockstepSpinner`` waits on a node's entities itself and takes raw messages straight from the
subscriptions: about twice the lock-step rate of any public executor here (see
docs/performance.md). That needs names rclpy does not promise to keep: its C extension's
``WaitSet``, ``RCLError`` and the ``take_message`` of a subscription handle. rclpy is pinned on
pip machines, but an apt machine gets whatever Jazzy ships, so ``missing_names()`` says which of
them this rclpy lacks, and ``qc_common.spin.spinner_for`` falls back to the public
``rclpy.experimental.EventsExecutor`` (with a warning) when any is missing.

``raw_publish`` and ``subscription_count`` skip the Python layer of a publisher (a lock, type
checks: 1-1.5 us of a 2 us call here) for what a node does at every step; where the publisher
handle lacks the name they return the public method.
"""

import inspect

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

__all__ = ['RCLError', 'REQUIRED', 'callback_takes_message_info', 'missing_names', 'raw_publish',
           'subscription_count', 'wait_set']

REQUIRED = {
    'WaitSet': ('add_client', 'add_service', 'add_subscription', 'add_timer', 'clear_entities',
                'get_ready_entities', 'wait'),
    'Subscription': ('take_message',),
    'RCLError': (),
}
"""Names of rclpy's C extension, and the attributes of each, that the spinner uses."""

RCLError = getattr(_rclpy, 'RCLError', RuntimeError)
"""What rcl calls raise (e.g. ``rclpy.init`` on malformed ``--ros-args``)."""


def missing_names(implementation=_rclpy) -> list:
    """The names of REQUIRED that ``implementation`` lacks, as ``'WaitSet.wait'`` etc."""
    missing = []
    for name, attributes in REQUIRED.items():
        owner = getattr(implementation, name, None)
        if owner is None:
            missing.append(name)
            continue
        missing += [f'{name}.{a}' for a in attributes if not hasattr(owner, a)]
    return missing


def wait_set(n_subscriptions, n_timers, n_clients, n_services, context):
    """A wait set of the C extension for that many entities of ``context``."""
    return _rclpy.WaitSet(n_subscriptions, 0, n_timers, n_clients, n_services, 0,
                          context.handle)


def callback_takes_message_info(callback) -> bool:
    """True if ``callback`` takes ``(message, message_info)``, as rclpy decides it (a callback
    that takes one argument gets the message alone)."""
    try:
        inspect.signature(callback).bind(object())
        return False
    except TypeError:
        return True


def raw_publish(publisher):
    """A function publishing serialized bytes (``bytes``) on ``publisher``: its handle's own
    when it has one, else ``publisher.publish``."""
    return getattr(publisher.handle, 'publish_raw', None) or publisher.publish


def subscription_count(publisher):
    """A function returning how many subscriptions ``publisher`` is matched with, as
    ``publisher.get_subscription_count`` does."""
    return (getattr(publisher.handle, 'get_subscription_count', None)
            or publisher.get_subscription_count)
