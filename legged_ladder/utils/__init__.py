"""Task registry, configuration helpers and rotation math."""
