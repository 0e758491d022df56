"""reply_retry: a reply the rmw drops (client's reader not discovered yet) is resent until it goes out.

The rmw's drop is only a RuntimeWarning from rclpy; here a fake ``send`` raises the same warning
for its first calls. The cross-process check against the real rmw (a client whose reader can never
match) is in test_node_params.py.
"""
from __future__ import annotations

import warnings

import pytest

from lego_planner_ros.reply_retry import DROPPED, retry_replies, send_once

pytestmark = pytest.mark.ros


class FakeService:
    srv_name = "/plan_path"

    def __init__(self, drops: int, other_warning: bool = False):
        self.drops, self.other_warning, self.calls, self.sent = drops, other_warning, 0, []

    def send_response(self, response, header):
        self.calls += 1
        if self.other_warning:
            warnings.warn("something else", UserWarning)
        if self.calls <= self.drops:
            warnings.warn(f"{DROPPED}: client will not receive response, at rmw_response.cpp:153", RuntimeWarning)
            return
        self.sent.append((response, header))


class Log:
    def __init__(self):
        self.lines = []

    def info(self, msg):
        self.lines.append(("info", msg))

    def error(self, msg):
        self.lines.append(("error", msg))


def test_dropped_reply_is_resent_until_delivered():
    srv, log = FakeService(drops=3), Log()
    retry_replies(srv, lambda: 5.0, log, pause=0.001)
    srv.send_response("resp", "hdr")
    assert srv.sent == [("resp", "hdr")] and srv.calls == 4
    assert log.lines and log.lines[0][0] == "info" and "after 4 attempts" in log.lines[0][1]


def test_first_send_that_goes_out_is_not_repeated_or_logged():
    srv, log = FakeService(drops=0), Log()
    retry_replies(srv, lambda: 5.0, log)
    srv.send_response("resp", "hdr")
    assert srv.calls == 1 and srv.sent == [("resp", "hdr")] and log.lines == []


def test_budget_spent_logs_an_error_and_returns():
    srv, log = FakeService(drops=10**9), Log()
    retry_replies(srv, lambda: 0.2, log, pause=0.01)
    srv.send_response("resp", "hdr")  # returns: never raises into the executor
    assert srv.sent == [] and srv.calls > 2
    assert log.lines[-1][0] == "error" and "reply dropped" in log.lines[-1][1]


def test_zero_budget_means_one_attempt():
    srv, log = FakeService(drops=10**9), Log()
    retry_replies(srv, lambda: 0.0, log)
    srv.send_response("resp", "hdr")
    assert srv.calls == 1 and log.lines[-1][0] == "error"


def test_other_warnings_are_reissued_not_swallowed():
    srv = FakeService(drops=0, other_warning=True)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert send_once(srv.send_response, "resp", "hdr")
    assert [str(w.message) for w in caught] == ["something else"]
