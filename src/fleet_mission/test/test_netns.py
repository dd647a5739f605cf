"""fleet_mission.netns without privileges: the command prefix, and the refusal where namespaces
cannot be created (test/test_two_hosts.py creates real ones and skips with this reason)."""
import pytest

from fleet_mission import netns


def test_a_command_in_a_namespace_is_prefixed_with_ip_netns_exec():
    assert netns.in_namespace('ns-a', ['fleet_sim', '--ros-args']) == ['ip', 'netns', 'exec', 'ns-a',
                                                                       'fleet_sim', '--ros-args']


def test_the_two_ends_have_their_own_namespace_device_and_address():
    a, b = netns.VethLink('t1').ends
    assert (a.namespace, a.device, a.ip) == ('t1-a', 'veth-a', '10.77.0.1')
    assert (b.namespace, b.device, b.ip) == ('t1-b', 'veth-b', '10.77.0.2')


def test_without_the_ip_command_namespaces_are_unavailable_and_say_why(monkeypatch):
    monkeypatch.setenv('PATH', '')
    with pytest.raises(netns.NetnsUnavailable, match='the ip command'):
        netns.VethLink('t2').create()


def test_a_failing_ip_command_is_unavailable_with_its_own_error_and_leaves_nothing(monkeypatch):
    calls = []

    def refuse(*args):
        calls.append(args)
        if args[:2] == ('netns', 'add') and len(calls) > 1:
            raise netns.IpCommandFailed("'ip netns add t3-b' failed: mkdir /run/netns failed: Permission denied")
        return ''
    monkeypatch.setattr(netns, '_ip', refuse)
    removed = []
    monkeypatch.setattr(netns.subprocess, 'run', lambda argv, **_: removed.append(argv))
    link = netns.VethLink('t3')
    with pytest.raises(netns.NetnsUnavailable, match='Permission denied'):
        link.create()
    assert removed == [['ip', 'netns', 'del', 't3-a']]     # the namespace made before the failure
