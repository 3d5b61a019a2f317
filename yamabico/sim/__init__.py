"""The 2D world of Yamabico 9: geometry, locomotion, sonar, devices and scenarios."""
