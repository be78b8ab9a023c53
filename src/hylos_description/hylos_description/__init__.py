"""The Hylos rover: its parameters (config/hylos.yaml), the Geometry loader, the frame
conventions and the URDF generator. The bottom of the package graph: it imports no other
hylos package and no rclpy."""
