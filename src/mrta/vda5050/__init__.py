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
