"""Teaching mode: abdomen map, clinical cases, pain model, exam engine and debrief (no Qt)."""
