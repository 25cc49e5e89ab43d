"""VDA 5050: mrta's dispatcher as the master control of AGVs over MQTT, and a fake AGV.

- ``mrta vda5050 run`` (:mod:`mrta.vda5050.master`): the online dispatcher
  as a VDA 5050 2.1.0 master control: ``state`` and ``connection`` in,
  ``order`` and ``instantActions`` out; task requests as JSON on MQTT.
- ``mrta vda5050 fake-agv`` (:mod:`mrta.vda5050.fake_agv`): a simulated
  vehicle that follows the standard.
- ``mrta vda5050 demo``: a broker, the master and fake AGVs in one command.
- :mod:`mrta.vda5050.messages`: topics, headers and checks against the
  official JSON schemas (shipped in ``schemas/``).

See ``docs/vda5050.md``. Importing this package imports neither paho-mqtt nor
jsonschema; the modules that need them do.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from mrta._lazy import attach

if TYPE_CHECKING:
    from mrta.vda5050.broker import Mosquitto
    from mrta.vda5050.fake_agv import AgvModel, run_fake_agv
    from mrta.vda5050.master import Master
    from mrta.vda5050.messages import parse_message, schema_errors
    from mrta.vda5050.orders import VehicleOrder

__getattr__, __dir__ = attach(
    __name__,
    {
        "mrta.vda5050.broker": ["Mosquitto"],
        "mrta.vda5050.fake_agv": ["AgvModel", "run_fake_agv"],
        "mrta.vda5050.master": ["Master"],
        "mrta.vda5050.messages": ["parse_message", "schema_errors"],
        "mrta.vda5050.orders": ["VehicleOrder"],
    },
)

__all__ = [
    "AgvModel",
    "Master",
    "Mosquitto",
    "VehicleOrder",
    "parse_message",
    "run_fake_agv",
    "schema_errors",
]
