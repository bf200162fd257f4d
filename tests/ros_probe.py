"""One in-process publish/subscribe round trip, shared by the set-up and message tests."""
from __future__ import annotations

import os


def round_trip(msg_type, message, name: str) -> list:
    """Publish ``message`` on a private topic until it comes back (bounded), on an own context."""
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"  # keep DDS on this machine
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    received: list = []
    context = Context()  # own context: no global state shared with other tests
    rclpy.init(context=context)
    try:
        node = rclpy.create_node(name, context=context)
        topic = f"{name}_{os.getpid()}"
        node.create_subscription(msg_type, topic, received.append, 10)
        publisher = node.create_publisher(msg_type, topic, 10)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        # Publish until the subscription has matched and a message came through; bounded by count.
        for _ in range(200):
            publisher.publish(message)
            executor.spin_once(timeout_sec=0.05)
            if received:
                break
        executor.shutdown()
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
    return received
