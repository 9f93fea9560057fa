"""The package against a real plant (`crane-plant serve` started by the `crane_plant`
fixture): the connection in lockstep, the refusals a client must expect and their exception
types, the control service, and the fixture's cleanup."""

from __future__ import annotations

import os

import pytest

import crane_hil as ch


def answer_until_final(conn: ch.PlantConnection, cmd_for=None) -> list[ch.PlantState]:
    states = []
    while True:
        st = conn.receive(timeout=300.0)
        states.append(st)
        if st.is_final:
            return states
        if st.is_paused:
            continue
        cmd = ch.ControllerCommand(answers_period=st.period_index)
        if cmd_for is not None:
            cmd.derricking = cmd_for(st)
        conn.send(cmd)


def test_lockstep_run_answers_every_period_and_ends_with_final(crane_plant):
    plant = crane_plant("--duration", "0.02")
    with plant.connect() as conn:
        info = conn.info
        assert info.protocol_version == ch.PROTOCOL_VERSION
        assert info.clock_mode == ch.ClockMode.LOCKSTEP
        periods = round(0.02 / info.control_period_s)
        states = answer_until_final(conn, lambda st: ch.DriveCommand.enabled(50.0, 0.0))
    assert plant.wait() == 0, plant.stderr
    final = states[-1]
    assert final.period_index == periods
    assert [s.period_index for s in states] == list(range(periods + 1))
    assert final.timing.commands_on_time == periods
    assert final.timing.missing_commands == 0
    # 50 V DC on α for 20 ms: current builds up along α, the drive runs.
    assert final.derricking.status_code == ch.Status.RUNNING
    assert final.derricking.current_magnitude_a > 1.0
    assert final.slewing.status_code == ch.Status.OFF


def test_a_second_controller_is_refused_and_an_observer_is_not(crane_plant):
    plant = crane_plant()
    with plant.connect() as first:
        with pytest.raises(ch.AlreadyControlled) as e:
            plant.connect()
        assert isinstance(e.value, ch.ConnectError)
        with plant.connect(controller=False) as observer:
            assert observer.info.plant_pid == first.info.plant_pid
            with pytest.raises(RuntimeError, match="observer cannot send"):
                observer.send(ch.ControllerCommand())


def test_no_plant_means_plant_not_running_after_the_timeout(tmp_path):
    root = str(tmp_path)
    os.chmod(root, 0o700)
    with pytest.raises(ch.PlantNotRunning):
        ch.PlantConnection.connect("nobody-here", timeout=0.1, root=root)
    with pytest.raises(ch.InvalidInstanceName):
        ch.PlantConnection.connect("bad name", timeout=0.1, root=root)


def test_control_service_pauses_and_refuses_bad_requests(crane_plant):
    plant = crane_plant()
    with plant.connect() as conn, plant.control() as ctl:
        st = conn.receive(timeout=300.0)
        conn.send(ch.ControllerCommand(answers_period=st.period_index))
        r = ctl.pause()
        assert r.status_code == ch.ControlStatus.ACCEPTED
        while not conn.receive(timeout=300.0).is_paused:
            pass
        with pytest.raises(ch.ControlRefused) as e:
            ctl.dc_link(ch.DriveId.DERRICKING, float("nan"))
        assert e.value.status == ch.ControlStatus.BAD_VALUE
        assert isinstance(e.value, ch.ControlError)
        bad = ch.ControlRequest(kind=ch.ControlKind.DC_LINK, drive=7, value1=500.0)
        with pytest.raises(ch.ControlRefused) as e:
            ctl.request(bad)
        assert e.value.status == ch.ControlStatus.BAD_DRIVE
        ctl.resume()


def test_the_fixture_removes_the_instance_after_the_test(crane_plant):
    plant = crane_plant()
    conn = plant.connect()
    assert ch.instance_shm_files(plant.name), "a running instance has shared memory"
    conn.close()
    plant.cleanup()
    assert plant.returncode == 0, plant.stderr
    assert ch.instance_shm_files(plant.name) == []
    assert not os.path.exists(plant.root)
    assert len(plant.name) <= 20
