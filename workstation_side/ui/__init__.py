"""The browser UI: live view, target selection, e-stop (docs/ui.md)."""
