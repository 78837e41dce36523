"""Shared pure-Python pieces of sanm-transport: SO(3)/S² algebra, config
loading, message<->array conversion. Nothing here imports rclpy except
``conversions`` (which needs the message types)."""
