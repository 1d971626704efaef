"""The entry point every rospy node of the package shares: start, build, spin, and fail loudly.

A node whose construction raises one of `errors` (a bad parameter, a missing weights file) logs the
reason as FATAL and returns exit status 1, instead of dying with a traceback.
"""
from typing import Callable, Sequence, Tuple, Type

import rospy


def run_node(name: str, make_node: Callable[[], object],
             errors: Tuple[Type[BaseException], ...] = (ValueError,), argv: Sequence[str] = None) -> int:
    rospy.init_node(name, argv=argv)
    try:
        node = make_node()  # noqa: F841 -- keeps the node's publishers and subscribers alive while spinning
    except errors as e:
        rospy.logfatal(f'{rospy.get_name()}: {e}')
        return 1
    rospy.spin()
    return 0
