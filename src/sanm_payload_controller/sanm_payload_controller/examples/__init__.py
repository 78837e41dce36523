"""Example controller plug-ins (sanm_payload_controller.plugins, docs/plugins.md):
``controller.kind: sanm_payload_controller.examples.pd_wrench:PDWrench``."""
