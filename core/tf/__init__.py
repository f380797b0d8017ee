"""core.tf"""
