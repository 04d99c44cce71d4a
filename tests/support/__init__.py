"""Helpers the tests share: an independent model of the car, checks of received episodes, a
demo node for the ros2cli tests. Test modules import these, never each other."""
