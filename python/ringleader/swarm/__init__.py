"""The decentralized runtime, one OS process per robot over Zenoh: the robot process
(``agent``: ``python -m ringleader.swarm.agent``), the orchestrator (``orchestrator``:
``ringleader swarm``), the batching relay (``relay``) and the router (``router``).

Nothing is imported here, so that starting a robot process loads only what it runs.
"""
