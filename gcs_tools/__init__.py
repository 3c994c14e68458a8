"""Ground-side tools: telemetry inspection, missions, parameters, reports."""
