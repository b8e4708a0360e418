"""Scripted pygame events through the one adapter module, under the dummy video driver."""

import pygame
import pytest

from peg_studio.input import open_source
from peg_studio.input.events import (
    AxisMoved,
    DeviceAdded,
    DeviceRemoved,
    JoyButtonPressed,
    JoyButtonReleased,
    KeyPressed,
    KeyReleased,
    MouseClicked,
)
from peg_studio.input.fake import FakeBackend, FakeJoystick
from peg_studio.input.pygame_events import EventAdapter
from peg_studio.tasks import load_task


@pytest.fixture
def display():
    pygame.display.init()
    pygame.display.set_mode((200, 200))
    pygame.event.clear()
    yield
    pygame.display.quit()


def post(kind, **attributes):
    pygame.event.post(pygame.event.Event(kind, **attributes))


def test_keys_mouse_and_joystick_round_trip(display):
    wheel = FakeJoystick(instance_id=7)
    adapter = EventAdapter(FakeBackend(wheel), screen_to_world=lambda p: (p[0] / 40, p[1] / 40))
    post(pygame.KEYDOWN, key=pygame.K_LEFT, mod=0, unicode="", scancode=0)
    post(pygame.KEYUP, key=pygame.K_SPACE, mod=0, unicode=" ", scancode=0)
    post(pygame.MOUSEBUTTONDOWN, pos=(60, 100), button=1)
    post(pygame.JOYDEVICEADDED, device_index=0, guid=wheel.guid)
    post(pygame.JOYAXISMOTION, instance_id=7, axis=2, value=-0.5)
    post(pygame.JOYBUTTONDOWN, instance_id=7, button=4)
    post(pygame.JOYBUTTONUP, instance_id=7, button=4)
    post(pygame.JOYDEVICEREMOVED, instance_id=7)
    post(pygame.JOYDEVICEADDED, device_index=3)  # no such device: reported, not fatal
    events = adapter.process(pygame.event.get())
    assert events == [
        KeyPressed("left"),
        KeyReleased("space"),
        MouseClicked((60, 100), 1, (1.5, 2.5)),
        DeviceAdded(0, wheel),
        AxisMoved(7, 2, -0.5),
        JoyButtonPressed(7, 4),
        JoyButtonReleased(7, 4),
        DeviceRemoved(7),
        DeviceAdded(3, None, "list index out of range"),
    ]
    assert adapter.devices == {}


def test_real_backend_reports_a_device_it_cannot_open(display):
    adapter = EventAdapter()
    post(pygame.JOYDEVICEADDED, device_index=0)
    (event,) = adapter.process(pygame.event.get())
    assert isinstance(event, DeviceAdded) and event.device is None and event.reason


def test_posted_events_drive_a_grid_and_a_wheel(display):
    task = load_task("grid-5x5")
    env = task.make_env(seed=0, slip=0.0)
    observation, info = env.reset(seed=0)
    source = open_source("mouse", task=task, env=env)
    adapter = EventAdapter(FakeBackend(), screen_to_world=lambda p: (p[0] / 40, p[1] / 40))
    post(pygame.MOUSEBUTTONDOWN, pos=(10, 50), button=1)  # world (0.25, 1.25): cell (1, 0)
    source.handle(adapter.process(pygame.event.get()))
    assert source.next_frame(observation, info).action == 1  # down

    car_task = load_task("car-2d")
    car = car_task.make_env(seed=0)
    observation, info = car.reset(seed=0)
    wheel = open_source("wheel", task=car_task, env=car)
    adapter = EventAdapter(FakeBackend(FakeJoystick(instance_id=2)))
    post(pygame.JOYDEVICEADDED, device_index=0)
    post(pygame.JOYAXISMOTION, instance_id=2, axis=3, value=-1.0)  # G29 brake fully pressed
    notices = wheel.handle(adapter.process(pygame.event.get()))
    assert [n.kind for n in notices] == ["connected"]
    frame = wheel.next_frame(observation, info)
    assert frame.control.brake == 1.0 and frame.control.throttle == 0.0
    post(pygame.JOYDEVICEREMOVED, instance_id=2)
    (notice,) = wheel.handle(adapter.process(pygame.event.get()))
    assert notice.pause and wheel.next_frame(observation, info).action is None
