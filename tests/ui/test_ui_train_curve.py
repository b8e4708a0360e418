"""The Train scene's learning curve grows while the worker trains, not only at the end."""

from peg_studio.ui.jobs import JobState

MAX_FRAMES = 3000


def test_the_curve_has_points_while_training_runs_and_cancel_keeps_them(studio):
    # The 15x15 grid trains for seconds (11250 episodes): long enough to see the curve grow.
    driver = studio("grid-15x15", size=(960, 640))
    driver.settle()
    driver.play([{"key": "t"}, {"wait": "jobs"}, {"key": "s"}], tail_frames=0)
    train = driver.scene
    job = train.train_job
    assert job is not None and job.running
    for _ in range(MAX_FRAMES):
        driver.app.frame(1 / 60)
        if len(job.points) >= 2 or not job.running:
            break
    assert job.running, f"training ended ({job.state}) before any curve point arrived"
    episodes = [x for x, _ in job.points]
    assert len(episodes) >= 2 and episodes == sorted(episodes) and episodes[0] > 0
    assert job.fraction < 0.9  # still in the Double-Q phase
    # Cancel, then give the scene its redraw interval (0.5 s of frames) to draw the points.
    driver.play([{"key": "escape"}, {"wait": "jobs"}, {"after": 40, "wait": "jobs"}])
    assert job.state is JobState.CANCELLED and train.status == "Training cancelled."
    assert train.curve is not None  # the partial curve was drawn into the scene
