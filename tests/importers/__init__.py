"""importer tests"""
