"""Graph YAML -> processes on emulated hosts, link emulation, supervision, recording."""
