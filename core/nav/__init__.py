"""core.nav"""
