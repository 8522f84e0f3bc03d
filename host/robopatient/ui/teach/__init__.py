"""The teaching kiosk: the controller around one exam engine at a time, the trainee window and its
flow, the instructor console, the painters of the abdomen map, the force gauge and the debrief,
and `kiosk --mode teach` (kiosk). It never imports ui.study."""
