"""The acoustic link's ROS parameters (acoustic_link): every one it declares, with its default, unit
and range, and the link configuration they make (ROS-free).

Default figures, for a WHOI Micromodem-class link: PSK at about 5 kbit/s with frames of a few hundred
bytes (the Micromodem's PSK rates run from a few hundred bit/s to about 5 kbit/s, its FSK rate is
80 bit/s), sound at 1500 m/s, one slot per vehicle and a longer one for the topside's plans.
"""
from __future__ import annotations

from typing import Any, List, Mapping

import numpy as np

from fleet_common.parameter_spec import ParameterSpec
from fleet_common.units import NS_PER_S

from .channel import ChannelConfig
from .link import LinkConfig

#: The link's random stream is its own: drawn from (seed, LINK_STREAM), the simulator's draws do not move it.
LINK_STREAM = 14


def _start_up(name, default, description, low=None, high=None, **fields) -> ParameterSpec:
    return ParameterSpec(name, default, description, low, high, read_only=True, **fields)


LINK_PARAMETERS: List[ParameterSpec] = [
    _start_up('vehicles', ['auv0', 'auv1', 'auv2'], 'vehicle names (topic namespaces), in TDMA slot order'),
    _start_up('state_rate_hz', 10.0, "the simulator's state rate: the control step plans are played at", 0.5, 200.0,
              unit='Hz'),
    _start_up('tdma.vehicle_slot_s', 0.5, 'length of each vehicle\'s slot (its state report)', 1e-3, 600.0,
              unit='s'),
    _start_up('tdma.topside_slot_s', 2.5, "length of the topside's slot (one plan frame per vehicle, back to back); "
              'the plans start when it ends', 1e-3, 600.0, unit='s'),
    _start_up('bit_rate_bps', 5000.0, 'bit rate of the modems', 1.0, 1e9, unit='bit/s'),
    _start_up('max_frame_bytes', 512, 'the largest frame the modems carry', 16, 65535, unit='B'),
    _start_up('sound_speed_mps', 1500.0, 'speed of sound (propagation delay = range / c)', 1000.0, 2000.0,
              unit='m/s'),
    _start_up('loss.probability', 0.1, 'probability that a frame is lost, at ranges up to loss.near_range_m',
              0.0, 1.0),
    _start_up('loss.near_range_m', 1000.0, 'range up to which the loss probability is loss.probability', 0.0, 1e6,
              unit='m'),
    _start_up('loss.max_range_m', 3000.0, 'range at which every frame is lost (linear rise from near_range_m)',
              1.0, 1e6, unit='m'),
    _start_up('topside_position_ned', [0.0, 0.0, 0.0], "the topside modem's position in world_ned", unit='m'),
    _start_up('fallback_after_s', 10.0, 'a vehicle without a plan to play holds its course (mu = 0) this long, '
              "then sends no mu and its controller's failsafe takes over", 0.0, 1e4, unit='s'),
    _start_up('seed', 0, 'seed of the losses (its own stream, so the simulator\'s draws do not change it)',
              0, 2**31 - 1),
    ParameterSpec('lockstep_wait_s', 2.0, 'lockstep: wall time to wait for the states of a step or the plans '
                  'the topside was asked for', 0.001, 60.0, unit='s'),
    ParameterSpec('end_time_s', 0.0, "the mission's last step: with exit_at_end, exit once it is answered; 0 = no end",
                  0.0, 1e9, unit='s'),
    ParameterSpec('exit_at_end', True, 'exit cleanly after the end_time_s step (nodes started by hand)'),
]


def link_seed(seed: int) -> int:
    """The channel's seed for a mission seed (its own stream)."""
    return int(np.random.SeedSequence([int(seed), LINK_STREAM]).generate_state(1)[0])


def link_config_from_parameters(values: Mapping[str, Any]) -> LinkConfig:
    """The link configuration of the node's parameter values (ValueError naming the parameter)."""
    channel = ChannelConfig(bit_rate_bps=float(values['bit_rate_bps']), max_frame_bytes=int(values['max_frame_bytes']),
                            sound_speed_mps=float(values['sound_speed_mps']),
                            loss_probability=float(values['loss.probability']),
                            near_range_m=float(values['loss.near_range_m']),
                            max_range_m=float(values['loss.max_range_m']), seed=link_seed(values['seed']))
    position = [float(x) for x in values['topside_position_ned']]
    if len(position) != 3:
        raise ValueError(f'topside_position_ned must have 3 values (got {len(position)})')
    return LinkConfig(float(values['tdma.vehicle_slot_s']), float(values['tdma.topside_slot_s']), channel,
                      tuple(position), int(round(NS_PER_S / float(values['state_rate_hz']))),
                      float(values['fallback_after_s']))
