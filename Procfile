recorder: exec .venv/bin/python -u -m recorder.main
sim: exec .venv/bin/python -u -m sim.main
sensory_memory: exec .venv/bin/python -u -m services.sensory_memory.main
perception: exec .venv/bin/python -u -m services.perception.main
workspace: exec .venv/bin/python -u -m services.workspace.main
global_workspace: exec .venv/bin/python -u -m services.global_workspace.main
procedural: exec .venv/bin/python -u -m services.procedural.main
sms: exec .venv/bin/python -u -m services.sms.main
