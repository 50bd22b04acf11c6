"""Player node: publishes the recorded CDR bytes of a bag with the recorded QoS and timing.

Services (std_srvs/Trigger): ``~/pause``, ``~/resume``, ``~/toggle_paused``. With a clock rate it also
publishes the bag time on ``/clock`` (rosgraph_msgs/Clock). Times are ns; rates are multiples of real time.
"""

import threading
import time

from rclpy.duration import Duration
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_srvs.srv import Trigger

from shaft_ros.bag import qos
from shaft_ros.bag.schema import message_class

NODE_NAME = "shaft_ros_player"
# Sleep in slices no longer than this while waiting, so pause and shutdown take effect promptly.
_MAX_SLEEP_S = 0.05


class Player(Node):
    """Replay ``reader`` (a BagReader) once per ``play()`` call.

    ``rate``: playback speed (0 = as fast as possible). ``start_offset_s`` [s] after the bag start.
    ``topics``: names to play (all if None). ``remap``: {recorded name: published name}.
    ``clock_hz``: publish /clock at this rate [Hz] (None = no clock).
    """

    def __init__(self, reader, *, rate=1.0, start_offset_s=0.0, topics=None, remap=None, clock_hz=None,
                 start_paused=False, node_name=NODE_NAME, **node_kwargs):
        super().__init__(node_name, **node_kwargs)
        self.reader = reader
        self.rate = float(rate)
        self.start_ns = reader.start_ns + int(start_offset_s * 1e9)
        self.topics = None if topics is None else set(topics)
        remap = remap or {}
        self._publishers_by_topic = {}
        for name, info in reader.topics.items():
            if self.topics is None or name in self.topics:
                self._publishers_by_topic[name] = self.create_publisher(
                    message_class(info.type), remap.get(name, name), qos.offer_for_recorded(info.qos_profiles)
                )
        self._running = threading.Event()
        if not start_paused:
            self._running.set()
        self._bag_now_ns = self.start_ns  # bag time of the last message sent
        self.published = 0
        for name, handler in (("pause", self._pause), ("resume", self._resume), ("toggle_paused", self._toggle)):
            self.create_service(Trigger, f"~/{name}", handler)
        if clock_hz:
            self._clock_publisher = self.create_publisher(Clock, "/clock", 10)
            self.create_timer(1.0 / clock_hz, self._publish_clock)

    # -- services -----------------------------------------------------------------------------------

    def _pause(self, request, response):
        self._running.clear()
        response.success, response.message = True, "paused"
        return response

    def _resume(self, request, response):
        self._running.set()
        response.success, response.message = True, "playing"
        return response

    def _toggle(self, request, response):
        return (self._resume if not self._running.is_set() else self._pause)(request, response)

    @property
    def paused(self):
        return not self._running.is_set()

    def _publish_clock(self):
        msg = Clock()
        now = self._bag_now_ns
        msg.clock.sec, msg.clock.nanosec = divmod(now, 1_000_000_000)
        self._clock_publisher.publish(msg)

    # -- playback -----------------------------------------------------------------------------------

    @property
    def position_s(self):
        """Bag time of the last message sent, from the bag start [s]."""
        return (self._bag_now_ns - self.reader.start_ns) * 1e-9

    def play(self, should_stop=lambda: False):
        """Publish every selected message once, paced by ``rate``; returns early when ``should_stop()``."""
        anchor_wall = anchor_bag = None  # wall time [s, monotonic] at which bag time anchor_bag [ns] is due
        for m in self.reader.messages(topics=self.topics, start_ns=self.start_ns):
            while True:
                if should_stop():
                    return
                if not self._running.is_set():
                    anchor_wall = None  # a pause shifts the schedule by its length
                    self._running.wait(_MAX_SLEEP_S)
                    continue
                if self.rate <= 0:
                    break
                if anchor_wall is None:
                    anchor_wall, anchor_bag = time.monotonic(), m.log_time_ns
                delay = anchor_wall + (m.log_time_ns - anchor_bag) * 1e-9 / self.rate - time.monotonic()
                if delay <= 0:
                    break
                time.sleep(min(delay, _MAX_SLEEP_S))
            self._publishers_by_topic[m.topic].publish(m.data)
            self._bag_now_ns = m.log_time_ns
            self.published += 1

    def wait_for_delivery(self, timeout_s=2.0):
        """Block until reliable subscribers acknowledged everything sent, or ``timeout_s`` [s] per topic."""
        for publisher in self._publishers_by_topic.values():
            publisher.wait_for_all_acked(Duration(seconds=timeout_s))
