"""The launcher's decisions without starting anything: options, knobs, processes, transport."""
import pytest

from usv_formation.launcher import (TUNING, Options, Tuning, UsageError, choose_transport, parse_args, plan,
                                    processes_of, read_tuning, take_domain)
from usv_formation.scenario import load_scenario


def test_options_parse_as_documented():
    o = parse_args(["s.yaml", "--no-lvtd", "--realtime", "2", "--split-bag", "15", "--fleet-leader", "--no-record"])
    assert (o.scenario, o.lvtd, o.realtime, o.rate, o.split, o.fleet, o.fleet_leader, o.record) == \
        ("s.yaml", False, True, 2.0, 15.0, True, True, False)
    assert parse_args(["s.yaml", "--realtime"]).rate == 1.0


@pytest.mark.parametrize("argv, says", [
    (["s.yaml", "--fleet", "--group-followers", "--no-record"], "choose one"),
    (["s.yaml", "--in-process", "--realtime"], "--in-process runs lock-step only"),
    (["s.yaml", "--step-timeout", "-1"], "--step-timeout must be a positive number, got '-1'"),
    (["a.yaml", "b.yaml"], "more than one scenario"),
    (["s.yaml", "--netns", "--in-process"], "--netns puts each process on a host of its own"),
])
def test_bad_options_name_the_option(argv, says):
    with pytest.raises(UsageError, match=says):
        parse_args(argv)


def test_knobs_default_and_wrap_the_nodes():
    t = read_tuning({})
    assert (t.executor, t.transport, t.recorder_prio, t.node_wrap, t.progress) == \
        ("events", "auto", ["nice", "-n", "10"], [], 5.0)
    t = read_tuning({"USV_EXECUTOR": "single", "USV_RECORDER_NICE": "idle", "USV_CPUS": "0"})
    assert t.executor == "single" and t.recorder_prio == ["chrt", "-i", "0"] and t.node_wrap == ["taskset", "-c", "0"]
    assert set(TUNING) >= {"USV_EXECUTOR", "USV_TRANSPORT", "USV_RECORDER_NICE", "USV_CPUS", "USV_RT_PRIORITY"}


def test_the_processes_of_a_run(line_path, tmp_path):
    s = load_scenario(line_path)
    o = parse_args([str(line_path)])
    procs = plan(o, Tuning(), s, tmp_path, tmp_path / "out", tmp_path / "out" / "b.mcap")
    assert [p.name for p in procs] == ["recorder", "leader", "follower_1", "follower_2", "simulator"]
    assert procs[0].argv[:3] == ["nice", "-n", "10"]
    assert "__ns:=/follower_1" in procs[2].argv and "lockstep:=true" in procs[2].argv
    assert f"metrics_path:={tmp_path / 'out' / 'metrics.json'}" in procs[-1].argv
    assert "wait_for_recorder:=true" in procs[-1].argv and "step_timeout_s:=2.0" in procs[-1].argv
    fleet = plan(parse_args([str(line_path), "--fleet-leader", "--no-record"]), Tuning(), s, tmp_path, tmp_path, None)
    assert [p.name for p in fleet] == ["fleet", "simulator"] and "--with-leader" in fleet[0].argv
    rx = plan(parse_args([str(line_path), "--record-topics", "/leader/.*|it's"]), Tuning(), s, tmp_path, tmp_path,
              tmp_path / "b.mcap")
    assert "topics_regex:='/leader/.*|it''s'" in rx[0].argv       # a YAML single-quoted string


def test_transport_auto_takes_udp_above_twenty_processes(line_path):
    s = load_scenario(line_path)
    assert processes_of(parse_args([str(line_path)]), s, True) == 5
    assert processes_of(parse_args([str(line_path), "--fleet-leader", "--no-record"]), s, False) == 2
    assert choose_transport("auto", 5) == ("shm", " (auto: 5 processes)")
    assert choose_transport("auto", 21) == ("udp", " (auto: 21 processes)")
    assert choose_transport("shm", 200) == ("shm", "")
    with pytest.raises(UsageError, match="121 processes"):
        choose_transport("udp", 121)


def test_domains_are_taken_in_turn_and_held(tmp_path):
    first, lock1 = take_domain(tmp_path)
    second, lock2 = take_domain(tmp_path)
    assert (first, second) == (1, 2)
    lock1.close()
    assert take_domain(tmp_path)[0] == 3             # turns, not the first free one
    assert Options().record


def test_a_node_started_by_hand_takes_the_fast_executor():
    """The events executor by default (the launcher's default too), not the single-threaded one."""
    from usv_transport.node import pop_executor_arg
    assert pop_executor_arg(["follower", "--ros-args"]) == ("events", ["follower", "--ros-args"])
    assert pop_executor_arg(["follower", "--executor", "single"])[0] == "single"
