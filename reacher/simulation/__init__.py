"""Environments outside the caller: in a process of their own (AsyncEnvironment), served over TCP
(server, protocol) and used from another machine (RemoteEnv) — thesis 5.2."""
