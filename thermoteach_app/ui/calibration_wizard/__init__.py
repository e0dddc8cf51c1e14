"""The guided calibration wizard (views over :mod:`thermoteach_app.core.calibration.wizard`)."""

from thermoteach_app.ui.calibration_wizard.wizard_widget import CalibrationWizardWidget, simulated_wizard

__all__ = ["CalibrationWizardWidget", "simulated_wizard"]
