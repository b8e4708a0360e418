"""The studio redraws no more than its screen needs, so a training worker keeps the CPU."""

import time

from peg_studio.ui import train as train_screen


def test_train_redraws_at_10_frames_a_second_while_training_and_30_otherwise(studio):
    driver = studio("grid-15x15", size=(960, 640))  # trains for seconds: long enough to look
    driver.settle()
    assert driver.app.frame_rate == 30  # Home: nothing moves by itself
    driver.play([{"key": "t"}, {"wait": "jobs"}], tail_frames=2)
    assert driver.scene.name == "train" and driver.app.frame_rate == 30
    driver.play([{"key": "s"}], tail_frames=1)
    assert driver.scene.train_job.running and driver.app.frame_rate == 10
    driver.wait_while(lambda: driver.scene.train_job is not None)
    assert driver.scene.status.startswith("Done") and driver.app.frame_rate == 30
    driver.play([{"key": "escape"}, {"key": "r"}], tail_frames=2)
    assert driver.scene.name == "record" and driver.app.frame_rate == 60  # the world moves


def test_the_curve_waits_ten_times_its_drawing_time_before_it_is_drawn_again(studio, monkeypatch):
    draw = train_screen.draw_curve

    def slow_draw(*args, **kwargs):
        time.sleep(0.3)
        return draw(*args, **kwargs)

    monkeypatch.setattr(train_screen, "draw_curve", slow_draw)
    driver = studio("grid-15x15", size=(960, 640))
    driver.settle()
    driver.play([{"key": "t"}, {"wait": "jobs"}, {"key": "s"}], tail_frames=0)
    train = driver.scene
    driver.wait_while(lambda: train.curve is None and train.train_job is not None, settle=False)
    assert train.curve is not None, "training ended before a curve was drawn"
    assert train.curve_wait >= 0.3 / train_screen.CURVE_DRAW_SHARE  # 3 s of frames, not 0.5
    driver.wait_while(lambda: train.train_job is not None)
    assert train.status.startswith("Done")
