"""sanm_payload_controller"""
