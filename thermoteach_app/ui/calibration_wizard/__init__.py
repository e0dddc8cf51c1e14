"""The guided calibration wizard (views over :mod:`thermoteach_app.core.calibration.wizard`)."""

from thermoteach_app.ui.calibration_wizard.wizard_widget import (
    CalibrationWizardWidget,
    real_wizard,
    simulated_wizard,
)

__all__ = ["CalibrationWizardWidget", "real_wizard", "simulated_wizard"]
