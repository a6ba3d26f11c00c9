"""The hardware model: devices, the PE-chain plan, its interpreter, cycle model, stream protocol."""
