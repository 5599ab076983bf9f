"""The parameter protocol: pymavlink and mavsdk list, read and set; tuning parameters drive the flight."""

from __future__ import annotations

import asyncio

import pytest
from mavsdk.asyncio.plugins.param import ParamAsync

from sim_harness.params import MAV_PARAM_TYPE_INT32, MAV_PARAM_TYPE_REAL32, Parameters
from tests.sim_harness.gcs import mavsdk_session
from tests.sim_harness.pymav import PymavlinkGcs
from tests.sim_harness.scenes import run

SPEED_PARAM = {"px4": ("MPC_XY_CRUISE", 1.0), "ardupilot": ("WPNAV_SPEED", 100.0)}


def test_integer_encoding_follows_the_flavour():
    px4 = Parameters("px4", {"ground_speed": 10.0})
    _id, value, kind, _count, _index = px4.wire("MAV_SYS_ID")
    assert kind == MAV_PARAM_TYPE_INT32 and value != 1.0  # PX4 sends int32 bytes inside the float
    assert px4.set("MAV_SYS_ID", value, kind) is None and px4.values["MAV_SYS_ID"] == 1
    ardupilot = Parameters("ardupilot", {"ground_speed": 10.0})
    assert ardupilot.wire("SYSID_THISMAV")[1] == 1.0
    assert ardupilot.wire("WPNAV_SPEED")[1:3] == (1000.0, MAV_PARAM_TYPE_REAL32)
    assert ardupilot.set("WPNAV_SPEED", 550.0, MAV_PARAM_TYPE_REAL32) == ("ground_speed", 5.5)
    assert ardupilot.set("WPNAV_SPEED", -1.0, MAV_PARAM_TYPE_REAL32) is None, (
        "a non-positive speed is kept out"
    )
    assert ardupilot.set("NO_SUCH", 1.0, MAV_PARAM_TYPE_REAL32) is None


@pytest.mark.e2e
@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_pymavlink_lists_reads_and_sets_parameters(autopilot):
    name, scale = SPEED_PARAM[autopilot]

    async def scenario():
        async with mavsdk_session(autopilot=autopilot, ground_speed_m_s=8.0) as session:
            with PymavlinkGcs(session.vehicle.address) as gcs:

                def exchange():
                    gcs.link.mav.param_request_list_send(1, 1)
                    values = [gcs.recv("PARAM_VALUE")]
                    while len(values) < values[0].param_count:
                        values.append(gcs.recv("PARAM_VALUE"))
                    gcs.link.mav.param_request_read_send(1, 1, name.encode(), -1)
                    read = gcs.recv("PARAM_VALUE")
                    gcs.link.mav.param_set_send(1, 1, name.encode(), 4.0 * scale, MAV_PARAM_TYPE_REAL32)
                    echoed = gcs.recv("PARAM_VALUE")
                    return values, read, echoed

                values, read, echoed = await asyncio.to_thread(exchange)
            assert sorted(v.param_index for v in values) == list(range(len(values)))
            assert (read.param_id, read.param_value) == (name, 8.0 * scale)
            assert (echoed.param_id, echoed.param_value) == (name, 4.0 * scale)
            assert session.vehicle.settings["ground_speed_m_s"] == 4.0
            assert session.vehicle.parameters[name] == 4.0 * scale

    run(scenario())


@pytest.mark.e2e
def test_mavsdk_param_plugin_reads_and_sets():
    async def scenario():
        async with mavsdk_session() as session:
            param = session.plugin(ParamAsync)
            assert await param.get_param_float("MPC_XY_CRUISE") == 10.0
            assert await param.get_param_int("MAV_SYS_ID") == 1
            await param.set_param_float("RTL_RETURN_ALT", 42.0)
            assert session.vehicle.settings["rtl_alt_m"] == 42.0

    run(scenario())
