"""Pure-numpy kinetostatic model of the Hylos rover (Grand, Ben Amar, Plumet 2010).

Nothing below this package imports rclpy.
"""
