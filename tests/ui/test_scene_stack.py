"""The scene stack's lifecycle and transitions, with plain objects and no window."""

import pytest

from peg_studio.ui.scenes import Pop, Push, Quit, Replace, Scene, SceneStack


class Probe(Scene):
    def __init__(self, name, log, *, opaque=True, fail_enter=False):
        self.name = name
        self.log = log
        self.opaque = opaque
        self.fail_enter = fail_enter

    def enter(self, context):
        self.log.append((self.name, "enter", context))
        if self.fail_enter:
            raise RuntimeError("cannot open")

    def exit(self):
        self.log.append((self.name, "exit"))

    def pause(self):
        self.log.append((self.name, "pause"))

    def resume(self, result=None):
        self.log.append((self.name, "resume", result))


def test_push_pause_pop_resume_order_with_result():
    log = []
    stack = SceneStack(context="ctx")
    home, record = Probe("home", log), Probe("record", log)
    stack.apply(Push(home))
    stack.apply(Push(record))
    assert stack.top is record
    stack.apply(Pop("saved"))
    assert stack.top is home
    assert log == [
        ("home", "enter", "ctx"),
        ("home", "pause"),
        ("record", "enter", "ctx"),
        ("record", "exit"),
        ("home", "resume", "saved"),
    ]


def test_replace_exits_old_and_enters_new_without_resuming_below():
    log = []
    stack = SceneStack()
    stack.apply(Push(Probe("a", log)))
    stack.apply(Push(Probe("b", log)))
    log.clear()
    stack.apply(Replace(Probe("c", log)))
    assert [scene.name for scene in stack] == ["a", "c"]
    assert log == [("b", "exit"), ("c", "enter", None)]


def test_quit_exits_every_scene_top_first():
    log = []
    stack = SceneStack()
    for name in "abc":
        stack.apply(Push(Probe(name, log)))
    log.clear()
    stack.apply(Quit())
    assert len(stack) == 0
    assert log == [("c", "exit"), ("b", "exit"), ("a", "exit")]


def test_failed_enter_leaves_the_stack_as_it_was_and_resumes_below():
    log = []
    stack = SceneStack()
    stack.apply(Push(Probe("home", log)))
    with pytest.raises(RuntimeError):
        stack.apply(Push(Probe("broken", log, fail_enter=True)))
    assert [scene.name for scene in stack] == ["home"]
    assert log[-1] == ("home", "resume", None)


def test_visible_includes_scenes_under_transparent_dialogs_only():
    stack = SceneStack()
    log = []
    stack.apply(Push(Probe("home", log)))
    stack.apply(Push(Probe("record", log)))
    stack.apply(Push(Probe("dialog", log, opaque=False)))
    assert [scene.name for scene in stack.visible()] == ["record", "dialog"]
    stack.apply(Pop())
    assert [scene.name for scene in stack.visible()] == ["record"]


def test_none_is_no_transition_and_junk_is_rejected():
    stack = SceneStack()
    stack.apply(None)
    assert len(stack) == 0
    with pytest.raises(TypeError):
        stack.apply("home")
