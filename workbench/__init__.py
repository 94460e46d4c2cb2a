"""Micro-acceleration workbench: reproduces Ignatov & Sazonov, KIAM preprint No. 91 (2008)."""
