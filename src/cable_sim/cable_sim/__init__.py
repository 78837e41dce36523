"""cable_sim"""
