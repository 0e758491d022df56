"""A stand-alone PlanPath server used by the interface test (runs in its own process).

It answers every request with a two-pose path from start to goal, echoes num_samples into the
stats, and reports INVALID_REQUEST for a NaN goal, so the test sees the generated types carry
data both ways across processes.
"""
import math
import sys

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from geometry_msgs.msg import PoseStamped
from lego_planner_msgs.srv import PlanPath
from lego_planner_ros.reply_retry import retry_replies


class EchoPlanServer(Node):
    def __init__(self):
        super().__init__("plan_path_echo_server")
        service = self.create_service(PlanPath, "plan_path", self.on_plan)
        retry_replies(service, lambda: 10.0, self.get_logger())  # a first call may race discovery

    def on_plan(self, request, response):
        goal = request.goal.pose.position
        if not all(math.isfinite(v) for v in (goal.x, goal.y, goal.z)):
            response.error_code = PlanPath.Response.INVALID_REQUEST
            response.error_msg = "goal has non-finite coordinates"
            return response
        response.path.header.frame_id = request.goal.header.frame_id
        for pose in (request.start, request.goal):
            p = PoseStamped()
            p.header.frame_id = request.goal.header.frame_id
            p.pose = pose.pose
            response.path.poses.append(p)
        response.error_code = PlanPath.Response.NONE
        response.stats.sampler = "echo"
        response.stats.num_learned_nodes = request.num_samples
        response.stats.path_cost = math.dist(
            (request.start.pose.position.x, request.start.pose.position.y),
            (goal.x, goal.y))
        return response


def main():
    rclpy.init(args=sys.argv)
    node = EchoPlanServer()
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    print("READY", flush=True)
    try:
        # bounded spin: rclpy may wake the executor before it shuts the context down, and an
        # unbounded spin() then waits forever
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.25)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:  # noqa: BLE001
        # SIGTERM shuts the context down between rclpy.ok() and spin_once's wait set ("the given
        # context is not valid", an RCLError, seen once in CI): a clean stop, as in
        # lego_planner_ros/runner.py; anything while the context is still ok is a real failure
        if rclpy.ok():
            raise
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
