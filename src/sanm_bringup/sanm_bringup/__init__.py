"""sanm_bringup"""
